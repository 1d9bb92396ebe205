/* anchor_step.h: a hand-written C99 step of the float "paper" controller (README "Processor in
 * the loop"): the benchmark anchor the generated controller is compared with, never part of the
 * product. Same API contract as the generated code (README "Embedded C"): step computes u with
 * the current weights (eqs. (11), (17)), then one forward-Euler step of eq. (22) with the
 * projection; a non-finite input or result leaves the weights unchanged and returns the last good
 * command with a negative code. Constants: scenario "paper" (9 diagonal nodes in [-2, 2], width 2,
 * bias basis; gains, floors, rates and initial weights of the scenario file). */
#ifndef NNBS_ANCHOR_H
#define NNBS_ANCHOR_H

typedef float nnbs_real;

#define NNBS_ANCHOR_NX 8
#define NNBS_ANCHOR_NR 4
#define NNBS_ANCHOR_NU 4
#define NNBS_ANCHOR_NW 160

typedef struct {
  float w[NNBS_ANCHOR_NW];      /* weights, per chain [V1 W1 V2 W2], 10 each */
  float u_last[NNBS_ANCHOR_NU]; /* last good command */
} nnbs_anchor_state;

void nnbs_anchor_init(nnbs_anchor_state *s);
int nnbs_anchor_step(nnbs_anchor_state *s, const float x[NNBS_ANCHOR_NX],
                     const float r[NNBS_ANCHOR_NR], float u[NNBS_ANCHOR_NU]);

#endif /* NNBS_ANCHOR_H */
