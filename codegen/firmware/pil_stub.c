/* pil_stub.c: see pil_stub.h. */
#include "pil_stub.h"

void pil_stub_init(pil_stub_state *s) { s->w[0] = (nnbs_real)0; }

int pil_stub_step(pil_stub_state *s, const nnbs_real x[NNBS_NX], const nnbs_real r[NNBS_NR],
                  nnbs_real u[NNBS_NU]) {
  int i;
  (void)r;
  for (i = 0; i < NNBS_NU; ++i) {
    u[i] = x[i % NNBS_NX] + s->w[0];
  }
  return 0;
}
