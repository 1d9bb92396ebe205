/* main.c: processor-in-the-loop firmware for an nnbs controller (README "Processor in the loop").
 *
 * Exchange with the host over Arm semihosting (QEMU: -semihosting-config enable=on,target=native):
 * the host creates two FIFOs in QEMU's working folder, "pil.in" (host -> firmware) and "pil.out"
 * (firmware -> host); all words little-endian, reals of the controller's precision (nnbs_real).
 *   boot:     firmware sends hello = {PIL_MAGIC, PIL_VERSION, NX, NR, NU, NW, sizeof(nnbs_real),
 *             sizeof(state)} (8 x uint32)
 *   request:  {cmd, seq} (2 x uint32), x[NX], r[NR]
 *   cmd STEP: rc = step(&state, x, r, u) between pil_mark_begin() and pil_mark_end();
 *             reply {rc (int32), seq, ticks, 0}, u[NU]; ticks: SysTick counts (processor clock)
 *             from just before the begin marker to just after the end marker (with QEMU's
 *             -icount, a count of instructions in units of the board's instructions per tick)
 *   cmd DONE: reply {PIL_MAGIC, stack high-water mark of step (bytes), steps, 0}, exit 0.
 * A fault exits non-zero through pil_fault. The controller is linked unchanged; this file reaches
 * it through the macros of codegen.build.harness_defines (NNBS_HEADER, NNBS_STATE, NNBS_INIT,
 * NNBS_STEP, NNBS_NX/NR/NU/NW). Test builds only: PIL_CORRUPT_WEIGHT=k adds 0.25 to weight k after
 * init; PIL_FAULT_AT=n executes an undefined instruction at request n; PIL_HANG_AT=n spins. */
#include <stdint.h>
#include NNBS_HEADER

#define PIL_MAGIC 0x53424e4eu /* "NNBS" */
#define PIL_VERSION 2u
#define PIL_CMD_STEP 1u
#define PIL_CMD_DONE 2u
#define PIL_EXIT_NO_PIPE 10
#define PIL_EXIT_PROTOCOL 11

/* Semihosting operations (Arm "Semihosting for AArch32 and AArch64", version 2). */
#define SH_OPEN 0x01
#define SH_WRITE 0x05
#define SH_READ 0x06
#define SH_WRITE0 0x04
#define SH_EXIT_EXTENDED 0x20
#define SH_APPLICATION_EXIT 0x20026u

/* The I/O helpers are always inlined into main: nothing but step goes below main's frame, so the
 * painted stack below it measures step alone. */
#define PIL_INLINE static inline __attribute__((always_inline))

/* SysTick (Armv7-M): control/status, reload, current value; free-running 24-bit down counter. */
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_MASK 0x00FFFFFFu

extern uint32_t _stack_bottom[];
void pil_mark_begin(void);
void pil_mark_end(void);
void pil_exit(int code);
void pil_fault(uint32_t kind, const uint32_t *frame);

PIL_INLINE int32_t semihost(uint32_t op, const void *arg) {
  register uint32_t r0 __asm__("r0") = op;
  register const void *r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return (int32_t)r0;
}

PIL_INLINE int32_t sh_open(const char *path, uint32_t len, uint32_t mode) {
  uint32_t block[3];
  block[0] = (uint32_t)(uintptr_t)path;
  block[1] = mode;
  block[2] = len;
  return semihost(SH_OPEN, block);
}

/* Transfer all n bytes of buf (op SH_READ or SH_WRITE); 0 on success. */
PIL_INLINE int sh_transfer(uint32_t op, int32_t fd, void *buf, uint32_t n) {
  uint32_t block[3];
  uint8_t *p = (uint8_t *)buf;
  while (n > 0u) {
    int32_t left;
    block[0] = (uint32_t)fd;
    block[1] = (uint32_t)(uintptr_t)p;
    block[2] = n;
    left = semihost(op, block);
    if (left < 0 || (uint32_t)left >= n) {
      return -1;
    }
    p += n - (uint32_t)left;
    n = (uint32_t)left;
  }
  return 0;
}

void pil_exit(int code) {
  uint32_t block[2];
  block[0] = SH_APPLICATION_EXIT;
  block[1] = (uint32_t)code;
  (void)semihost(SH_EXIT_EXTENDED, block);
  for (;;) {
  }
}

static void put_hex(char *out, uint32_t v) {
  int k;
  for (k = 7; k >= 0; --k) {
    uint32_t d = v & 0xfu;
    out[k] = (char)(d < 10u ? '0' + (int)d : 'a' + (int)d - 10);
    v >>= 4;
  }
}

/* Any exception: print "pil: fault K pc=... cfsr=... hfsr=..." on the semihosting console and exit
 * with code 100 + K (K: 1 NMI, 2 HardFault, 3 MemManage, 4 BusFault, 5 UsageFault, 6 other). */
void pil_fault(uint32_t kind, const uint32_t *frame) {
  static char msg[] = "pil: fault K pc=........ cfsr=........ hfsr=........\n";
  msg[11] = (char)('0' + (int)kind);
  put_hex(msg + 16, frame[6]);
  put_hex(msg + 30, *(volatile const uint32_t *)0xE000ED28u);
  put_hex(msg + 44, *(volatile const uint32_t *)0xE000ED2Cu);
  (void)semihost(SH_WRITE0, msg);
  pil_exit(100 + (int)kind);
}

/* Lowest address of the painted stack that has been written (the first word from the bottom
 * that no longer holds PIL_PAINT). */
static uintptr_t pil_stack_low(void) {
  const uint32_t *p = _stack_bottom;
  while (*p == (uint32_t)PIL_PAINT) {
    ++p;
  }
  return (uintptr_t)p;
}

typedef struct {
  uint32_t cmd, seq;
  nnbs_real x[NNBS_NX];
  nnbs_real r[NNBS_NR];
} pil_request;

typedef struct {
  int32_t rc;
  uint32_t seq, ticks, pad;
  nnbs_real u[NNBS_NU];
} pil_reply;

static NNBS_STATE state;

int main(void) {
  static const char in_name[] = "pil.in", out_name[] = "pil.out";
  pil_request req;
  pil_reply rep;
  uint32_t words[8], steps = 0u;
  uintptr_t sp = 0u;
  int32_t fd_in = sh_open(in_name, sizeof in_name - 1u, 1u);   /* "rb" */
  int32_t fd_out = sh_open(out_name, sizeof out_name - 1u, 5u); /* "wb" */
  if (fd_in < 0 || fd_out < 0) {
    return PIL_EXIT_NO_PIPE;
  }
  NNBS_INIT(&state);
  SYST_RVR = SYST_MASK;
  SYST_CVR = 0u;
  SYST_CSR = 5u; /* enable, processor clock, no interrupt */
  rep.pad = 0u;
#ifdef PIL_CORRUPT_WEIGHT
  state.w[PIL_CORRUPT_WEIGHT] += (nnbs_real)0.25;
#endif
  words[0] = PIL_MAGIC;
  words[1] = PIL_VERSION;
  words[2] = NNBS_NX;
  words[3] = NNBS_NR;
  words[4] = NNBS_NU;
  words[5] = NNBS_NW;
  words[6] = (uint32_t)sizeof(nnbs_real);
  words[7] = (uint32_t)sizeof state;
  if (sh_transfer(SH_WRITE, fd_out, words, sizeof words) != 0) {
    return PIL_EXIT_NO_PIPE;
  }
  for (;;) {
    if (sh_transfer(SH_READ, fd_in, &req, sizeof req) != 0) {
      return PIL_EXIT_PROTOCOL;
    }
    if (req.cmd == PIL_CMD_DONE) {
      break;
    }
    if (req.cmd != PIL_CMD_STEP) {
      return PIL_EXIT_PROTOCOL;
    }
#ifdef PIL_FAULT_AT
    if (steps == (uint32_t)PIL_FAULT_AT) {
      __asm__ volatile("udf #0");
    }
#endif
#ifdef PIL_HANG_AT
    while (steps == (uint32_t)PIL_HANG_AT) {
    }
#endif
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    rep.ticks = SYST_CVR;
    pil_mark_begin();
    rep.rc = NNBS_STEP(&state, req.x, req.r, rep.u);
    pil_mark_end();
    rep.ticks = (rep.ticks - SYST_CVR) & SYST_MASK;
    rep.seq = req.seq;
    ++steps;
    if (sh_transfer(SH_WRITE, fd_out, &rep, sizeof rep) != 0) {
      return PIL_EXIT_PROTOCOL;
    }
  }
  words[0] = PIL_MAGIC;
  words[1] = steps > 0u ? (uint32_t)(sp - pil_stack_low()) : 0u;
  words[2] = steps;
  words[3] = 0u;
  if (sh_transfer(SH_WRITE, fd_out, words, 4u * sizeof words[0]) != 0) {
    return PIL_EXIT_PROTOCOL;
  }
  return 0;
}
