/* The linear structure's physical specimen (paper-notes N15) as an FMU: a grounded mass-spring-damper
 * whose interface pose the actuator imposes. The load cell reads
 *     F = m_P a + c_P v + k_P x    [N]
 * at the achieved pose x [m], rate v [m/s] and acceleration a [m/s2]: no state of its own, the output
 * feeds through from the inputs at the end of each step. */
#include "slave.h"

void model_start(Instance *m) { (void)m; }

int model_step(Instance *m, double t, double h) {
    (void)m; (void)t; (void)h;
    return 0;
}

void model_outputs(Instance *m) {
    double *r = m->r;
    r[VR_F] = r[VR_m_P] * r[VR_a] + r[VR_c_P] * r[VR_v] + r[VR_k_P] * r[VR_x];
}
