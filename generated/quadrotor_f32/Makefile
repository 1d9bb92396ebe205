# Builds libnnbs_quadrotor_f32.a from the generated sources (nnbs codegen, CasADi 3.8.2).
# Cross-compile, e.g.: make CC=arm-none-eabi-gcc CFLAGS="-std=c99 -Os -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard"
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic
SRC = nnbs_quadrotor_f32.c nnbs_quadrotor_f32_eval.c
OBJ = $(SRC:.c=.o)

all: libnnbs_quadrotor_f32.a

libnnbs_quadrotor_f32.a: $(OBJ)
	$(AR) rcs $@ $(OBJ)

%.o: %.c nnbs_quadrotor_f32.h nnbs_quadrotor_f32_eval.h
	$(CC) $(CFLAGS) -c $< -o $@

clean:
	rm -f $(OBJ) libnnbs_quadrotor_f32.a

.PHONY: all clean
