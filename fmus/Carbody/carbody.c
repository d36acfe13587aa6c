/* Carbody: a rigid body with 6 DOF about its static position (paper Table 1), small rotations.
 *
 *   m r'' = F_front + F_rear - m g e_z
 *   I w'  = p_front x F_front + p_rear x F_rear + T_front + T_rear     (I diagonal; gyroscopic terms of the
 *                                                                     small rates neglected)
 * with p the interface points relative to the centre of gravity, p = (+-interface.x, 0, interface.z). A point p
 * of the body moves by r + phi x p, with velocity v + w x p and acceleration v' + w' x p (the centripetal part
 * w x (w x p) is of second order in the small rates and left out). Track frame: x forward, y left, z up.
 *
 * Optionally (bending.frequency > 0) the first vertical bending mode, the carbody as a free-free uniform beam of
 * bending.length (docs/effects.md): the vertical motion of a point at x gains phi(x) q, with the shape phi of the
 * beam's first free-free mode scaled to 1 at mid-car, and
 *   M_q (q'' + 2 zeta w_b q' + w_b^2 q) = phi(x_front) F_front,z + phi(x_rear) F_rear,z
 * (the distributed weight has no share in the mode: its shape has zero mean). The pivots' static loads bend the
 * body by the sag q_s; q and the outputs measure from that static shape, so the run starts at rest. */
#include <math.h>

#include "unit.h"

/* the first free-free bending mode of a uniform beam: beta L and the ratio of its shape (Blevins, Formulas for
 * Natural Frequency and Mode Shape, table 8-1) */
static const double BEAM_BL = 4.730040745, BEAM_SIGMA = 0.982502215;

static double free_free_shape(double xi) { /* xi in [0, 1] along the beam; 2 at the ends */
    double b = BEAM_BL * xi;
    return cosh(b) + cos(b) - BEAM_SIGMA * (sinh(b) + sin(b));
}

/* the mode's shape at x (m from the centre of gravity), 1 at mid-car; beyond the ends it is held at its end value */
static double bending_shape(const Instance *inst, double x) {
    double xi = fmin(fmax(0.5 + x / RV(bending_length), 0.0), 1.0);
    return free_free_shape(xi) / free_free_shape(0.5);
}

static int bending(const Instance *inst) { return RV(bending_frequency) > 0.0; }

fmi2Status unit_calculate_parameters(Instance *inst) {
    REQUIRE_ALL(inst, unit_require_positive, {R_mass, R_inertia_1, R_inertia_2, R_inertia_3, R_integrator_stepSize});
    REQUIRE_ALL(inst, unit_require_finite, {R_gravity, R_interface_x, R_interface_z, R_sensor_1_x, R_sensor_1_y,
                R_sensor_1_z, R_sensor_2_x, R_sensor_2_y, R_sensor_2_z, R_sensor_3_x, R_sensor_3_y, R_sensor_3_z});
    REQUIRE_ALL(inst, unit_require_nonnegative, {R_bending_frequency, R_bending_damping});
    if (!unit_require_positive(inst, R_bending_length)) return fmi2Error;
    /* the modal mass, m/L times the integral of the shape squared (Simpson's rule, 200 intervals) */
    double sum = 0.0, c = free_free_shape(0.5);
    for (int k = 0; k <= 200; k++) {
        double phi = free_free_shape(k / 200.0) / c;
        sum += (k == 0 || k == 200 ? 1.0 : k % 2 ? 4.0 : 2.0) * phi * phi;
    }
    RV(bending_modalMass) = RV(mass) * sum / 600.0;
    double rate = 2.0 * 3.14159265358979323846 * RV(bending_frequency);
    if (rate * RV(integrator_stepSize) > 1.0) {
        unit_error(inst, "Parameter integrator.stepSize = %g s is too long for the bending mode at %g Hz; %g s will "
                         "do.", RV(integrator_stepSize), RV(bending_frequency), 0.5 / rate);
        return fmi2Error;
    }
    return fmi2OK;
}

void unit_initialize_states(Instance *inst) {
    /* at the static position and at rest: the static forces among the inputs balance the weight */
    for (int k = 0; k < 3; k++) VEC(r)[k] = VEC(phi)[k] = VEC(v)[k] = VEC(w)[k] = 0.0;
    RV(bending_q) = RV(bending_qd) = 0.0;
}

/* the static sag: the mode's deflection under the pivots' static loads, from which bending.q measures */
static double bending_sag(const Instance *inst) {
    double w = 2.0 * 3.14159265358979323846 * RV(bending_frequency);
    double g = RV(mass) * RV(gravity);  /* the static loads carry the weight, half at each pivot */
    return 0.5 * g * (bending_shape(inst, RV(interface_x)) + bending_shape(inst, -RV(interface_x))) /
           (RV(bending_modalMass) * w * w);
}

void unit_derivatives(Instance *inst) {
    const double pf[3] = {RV(interface_x), 0.0, RV(interface_z)}, pr[3] = {-RV(interface_x), 0.0, RV(interface_z)};
    const double inertia[3] = {RV(inertia_1), RV(inertia_2), RV(inertia_3)};
    double mf[3], mr[3];
    cross3(pf, VEC(front_f), mf);
    cross3(pr, VEC(rear_f), mr);
    for (int k = 0; k < 3; k++) {
        double force = VEC(front_f)[k] + VEC(rear_f)[k] - (k == 2 ? RV(mass) * RV(gravity) : 0.0);
        VEC(der_r)[k] = VEC(v)[k];
        VEC(der_phi)[k] = VEC(w)[k];
        VEC(der_v)[k] = force / RV(mass);
        VEC(der_w)[k] = (mf[k] + mr[k] + VEC(front_t)[k] + VEC(rear_t)[k]) / inertia[k];
    }
    RV(der_bending_q) = RV(bending_qd);
    RV(der_bending_qd) = 0.0;
    if (bending(inst)) {
        double w = 2.0 * 3.14159265358979323846 * RV(bending_frequency);
        double force = bending_shape(inst, RV(interface_x)) * VEC(front_f)[2] +
                       bending_shape(inst, -RV(interface_x)) * VEC(rear_f)[2];
        /* q from the static shape: the modal force of the static loads is balanced by w^2 q_s */
        RV(der_bending_qd) = force / RV(bending_modalMass) - w * w * (RV(bending_q) + bending_sag(inst)) -
                             2.0 * RV(bending_damping) * w * RV(bending_qd);
    }
}

/* displacement and velocity, and the acceleration if a is given, of the body point p (with the bending mode's
 * share in z) */
static void point_motion(Instance *inst, const double p[3], double *dr, double *v, double *a) {
    double c[3], shape = bending(inst) ? bending_shape(inst, p[0]) : 0.0;
    cross3(VEC(phi), p, c);
    for (int k = 0; k < 3; k++) dr[k] = VEC(r)[k] + c[k];
    dr[2] += shape * RV(bending_q);
    cross3(VEC(w), p, c);
    for (int k = 0; k < 3; k++) v[k] = VEC(v)[k] + c[k];
    v[2] += shape * RV(bending_qd);
    if (a) {
        cross3(VEC(der_w), p, c);
        for (int k = 0; k < 3; k++) a[k] = VEC(der_v)[k] + c[k];
        a[2] += shape * RV(der_bending_qd);
    }
}

void unit_outputs(Instance *inst) {
    const double pf[3] = {RV(interface_x), 0.0, RV(interface_z)}, pr[3] = {-RV(interface_x), 0.0, RV(interface_z)};
    point_motion(inst, pf, VEC(front_r), VEC(front_v), NULL);
    point_motion(inst, pr, VEC(rear_r), VEC(rear_v), NULL);
    const double sensors[3][3] = {{RV(sensor_1_x), RV(sensor_1_y), RV(sensor_1_z)},
                                  {RV(sensor_2_x), RV(sensor_2_y), RV(sensor_2_z)},
                                  {RV(sensor_3_x), RV(sensor_3_y), RV(sensor_3_z)}};
    double *acceleration[3] = {VEC(sensor_1_a), VEC(sensor_2_a), VEC(sensor_3_a)};
    for (int s = 0; s < 3; s++) {
        double dr[3], v[3];
        point_motion(inst, sensors[s], dr, v, acceleration[s]);
    }
}
