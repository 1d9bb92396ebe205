/* anchor_step.c: see anchor_step.h. Plain loops over the chains, nodes and weights. */
#include "anchor_step.h"

#include <math.h>

#define NODES 9   /* Gaussian nodes per step */
#define L 10      /* basis size: the nodes and the bias */
#define CHAIN_W 40

static const float centre[NODES] = {-2.0f, -1.5f, -1.0f, -0.5f, 0.0f, 0.5f, 1.0f, 1.5f, 2.0f};
static const float g_min[NNBS_ANCHOR_NU][2] = {{0.1f, 0.5f}, {0.1f, 3.0f}, {0.1f, 4.0f}, {0.1f, 3.0f}};
static const float K[2] = {10.0f, 8.0f};
static const float beta = 0.2f, xi = 0.2f, eta = 0.01f, Ts = 0.001f;

void nnbs_anchor_init(nnbs_anchor_state *s) {
  int i, j;
  for (i = 0; i < NNBS_ANCHOR_NW; ++i) s->w[i] = 0.0f;
  for (j = 0; j < NNBS_ANCHOR_NU; ++j) {
    s->w[CHAIN_W * j + L + NODES] = g_min[j][0];         /* W1 bias: G^ starts on its floor */
    s->w[CHAIN_W * j + 3 * L + NODES] = g_min[j][1];     /* W2 bias */
    s->u_last[j] = 0.0f;
  }
  s->w[2 * L + NODES] = -2.38383007f;                    /* V2 bias of z: -g_min_2 m g / s_r1 */
}

static int all_finite(const float *v, int n) {
  int i;
  for (i = 0; i < n; ++i) {
    if (!isfinite(v[i])) return 0;
  }
  return 1;
}

/* One step's weight update (eq. (22) with the projection), V and W of L entries each. */
static void update(const float *theta, float tt, float z, float drive, float G_raw, float gmin,
                   const float *V, const float *W, float *Vn, float *Wn) {
  float d_V = xi * eta, c_W = (beta * drive) * z, d_W = beta * eta;
  float along = c_W * tt - d_W * G_raw;
  int k;
  if (G_raw <= gmin && along < 0.0f && tt >= 1e-12f) c_W = c_W - along / fmaxf(tt, 1e-12f);
  for (k = 0; k < L; ++k) {
    Vn[k] = V[k] + (((Ts * xi) * z) * theta[k] - (Ts * d_V) * V[k]);
    Wn[k] = W[k] + ((Ts * c_W) * theta[k] - (Ts * d_W) * W[k]);
  }
}

int nnbs_anchor_step(nnbs_anchor_state *s, const float x[NNBS_ANCHOR_NX],
                     const float r[NNBS_ANCHOR_NR], float u[NNBS_ANCHOR_NU]) {
  float wn[NNBS_ANCHOR_NW];
  int i, j, k;
  if (!all_finite(x, NNBS_ANCHOR_NX) || !all_finite(r, NNBS_ANCHOR_NR)) {
    for (j = 0; j < NNBS_ANCHOR_NU; ++j) u[j] = s->u_last[j];
    return -1;
  }
  for (j = 0; j < NNBS_ANCHOR_NU; ++j) {
    const float x1 = x[2 * j], x2 = x[2 * j + 1];
    const float *w = s->w + CHAIN_W * j;
    float theta[L], F[2], G_raw[2], z[2], tt = 0.0f, cmd = 0.0f;
    for (k = 0; k < NODES; ++k) {
      const float d1 = x1 - centre[k], d2 = x2 - centre[k];
      theta[k] = expf(-0.125f * (d1 * d1 + d2 * d2));    /* eq. (19), 1 / (2 b^2) = 1/8 */
    }
    theta[NODES] = 1.0f;
    for (k = 0; k < L; ++k) tt += theta[k] * theta[k];
    z[0] = x1 - r[j];                                     /* eq. (7) */
    for (i = 0; i < 2; ++i) {
      float G;
      F[i] = 0.0f;
      G_raw[i] = 0.0f;
      for (k = 0; k < L; ++k) {
        F[i] += w[2 * L * i + k] * theta[k];
        G_raw[i] += w[2 * L * i + L + k] * theta[k];
      }
      G = G_raw[i] > g_min[j][i] ? G_raw[i] : g_min[j][i];
      cmd = (-F[i] - K[i] * z[i]) / G;                    /* eq. (11), then (17) */
      if (i == 0) z[1] = x2 - cmd;                        /* eq. (7) */
    }
    u[j] = cmd;
    for (i = 0; i < 2; ++i) {
      update(theta, tt, z[i], i == 0 ? x2 : cmd, G_raw[i], g_min[j][i], w + 2 * L * i,
             w + 2 * L * i + L, wn + CHAIN_W * j + 2 * L * i, wn + CHAIN_W * j + 2 * L * i + L);
    }
  }
  if (!all_finite(u, NNBS_ANCHOR_NU) || !all_finite(wn, NNBS_ANCHOR_NW)) {
    for (j = 0; j < NNBS_ANCHOR_NU; ++j) u[j] = s->u_last[j];
    return -2;
  }
  for (i = 0; i < NNBS_ANCHOR_NW; ++i) s->w[i] = wn[i];
  for (j = 0; j < NNBS_ANCHOR_NU; ++j) s->u_last[j] = u[j];
  return 0;
}
