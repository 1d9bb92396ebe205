/* pil_stub.h: a controller that computes nothing (u := x[0..NU-1] mod NX), linked instead of the
 * real one to measure the firmware without a controller (codegen.firmware.stub_firmware). The
 * build passes NNBS_NX, NNBS_NR, NNBS_NU, NNBS_NW as numbers and PIL_STUB_REAL as the real type. */
#ifndef PIL_STUB_H
#define PIL_STUB_H

typedef PIL_STUB_REAL nnbs_real;

typedef struct {
  nnbs_real w[1];
} pil_stub_state;

void pil_stub_init(pil_stub_state *s);
int pil_stub_step(pil_stub_state *s, const nnbs_real x[NNBS_NX], const nnbs_real r[NNBS_NR],
                  nnbs_real u[NNBS_NU]);

#endif /* PIL_STUB_H */
