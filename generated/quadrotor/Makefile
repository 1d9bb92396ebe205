# Builds libnnbs_quadrotor.a from the generated sources (nnbs codegen, CasADi 3.8.2).
# Cross-compile, e.g.: make CC=arm-none-eabi-gcc CFLAGS="-std=c99 -Os -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard"
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic
SRC = nnbs_quadrotor.c nnbs_quadrotor_eval.c
OBJ = $(SRC:.c=.o)

all: libnnbs_quadrotor.a

libnnbs_quadrotor.a: $(OBJ)
	$(AR) rcs $@ $(OBJ)

%.o: %.c nnbs_quadrotor.h nnbs_quadrotor_eval.h
	$(CC) $(CFLAGS) -c $< -o $@

clean:
	rm -f $(OBJ) libnnbs_quadrotor.a

.PHONY: all clean
