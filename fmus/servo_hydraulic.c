/* The servo-hydraulic actuator of one channel (mechanics/servo_hydraulic.py: the RTHS benchmark's
 * servo-valve, chamber and control-structure interaction under a P controller) as an FMU.
 *
 *     state' = A state + B x_ref,   state = (x, x', f, q, q'),   (x, x', x'') = C state
 *
 * integrated by classical RK4 in ceil(h / h_max) equal sub-steps over each step, the desired stroke
 * x_ref(t) followed through the derivatives the master sets at the step's start (canInterpolateInputs).
 * The arithmetic is that of hybridlab's own kernel (servo_hydraulic.advance), operation for operation.
 * Strokes are in the channel's unit (m or rad), as the built-in model's. */
#include <math.h>

#include "slave.h"

#define NS 5

static void matrices(const double *r, double A[NS][NS], double B[NS], double C[3][NS]) {
    for (int i = 0; i < NS; i++) {
        B[i] = 0.0;
        for (int j = 0; j < NS; j++) A[i][j] = 0.0;
    }
    A[0][1] = 1.0;
    A[1][0] = -r[VR_k_s] / r[VR_m_s];
    A[1][1] = -r[VR_c_s] / r[VR_m_s];
    A[1][2] = 1.0 / r[VR_m_s];
    A[2][1] = -r[VR_a2];
    A[2][2] = -r[VR_a3];
    A[2][3] = 1.0;
    A[3][4] = 1.0;
    A[4][0] = -r[VR_a1b0] * r[VR_gain];
    A[4][3] = -r[VR_b2];
    A[4][4] = -r[VR_b1];
    B[4] = r[VR_a1b0] * r[VR_gain];
    for (int j = 0; j < NS; j++) {
        C[0][j] = C[1][j] = 0.0;
        C[2][j] = A[1][j];
    }
    C[0][0] = C[1][1] = 1.0;
}

static void rates(const Instance *m, double A[NS][NS], const double B[NS], double s, const double *x,
                  double *dx) {
    double u = input_at(m, VR_x_ref, s);
    for (int r = 0; r < NS; r++) {
        double acc = B[r] * u;
        for (int c = 0; c < NS; c++) acc += A[r][c] * x[c];
        dx[r] = acc;
    }
}

void model_start(Instance *m) {
    for (int i = 0; i < NS; i++) m->state[i] = 0.0; /* at rest on a zero stroke */
}

int model_step(Instance *m, double t, double dt) {
    (void)t;
    double A[NS][NS], B[NS], C[3][NS], k[4][NS], xt[NS];
    double *x = m->state;
    if (!(m->r[VR_h_max] > 0.0)) return 1;
    int n = (int)ceil(dt / m->r[VR_h_max] - 1e-9);
    if (n < 1) n = 1;
    double h = dt / n;
    matrices(m->r, A, B, C);
    for (int step = 0; step < n; step++) {
        double s = step * h;
        rates(m, A, B, s, x, k[0]);
        for (int r = 0; r < NS; r++) xt[r] = x[r] + 0.5 * h * k[0][r];
        rates(m, A, B, s + 0.5 * h, xt, k[1]);
        for (int r = 0; r < NS; r++) xt[r] = x[r] + 0.5 * h * k[1][r];
        rates(m, A, B, s + 0.5 * h, xt, k[2]);
        for (int r = 0; r < NS; r++) xt[r] = x[r] + h * k[2][r];
        rates(m, A, B, s + h, xt, k[3]);
        for (int r = 0; r < NS; r++) x[r] += h / 6.0 * (k[0][r] + 2.0 * k[1][r] + 2.0 * k[2][r] + k[3][r]);
    }
    return 0;
}

void model_outputs(Instance *m) {
    double A[NS][NS], B[NS], C[3][NS];
    matrices(m->r, A, B, C);
    const int out[3] = {VR_x, VR_x_d, VR_x_dd};
    for (int r = 0; r < 3; r++) {
        double acc = 0.0;
        for (int c = 0; c < NS; c++) acc += C[r][c] * m->state[c];
        m->r[out[r]] = acc;
    }
    m->r[VR_f] = m->state[2];
    m->r[VR_q] = m->state[3];
}
