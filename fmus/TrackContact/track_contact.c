/* TrackContact: one wheelset on its stretch of track; see docs/vehicle.md and docs/contact.md.
 *
 * Wheelset: x, y, z, roll, yaw (the spin follows the rolling at V/r0, so pitch is not a state), with the
 * gyroscopic coupling of the spin. Rails: each a rigid mass on a viscoelastic bed, vertical and lateral, whose
 * base follows the irregularities: z_base = vertical +- crossLevel/2, y_base = alignment +- gauge/2 (left +).
 * Contact, per wheel: the geometry from the table of the contact search (contact_table.h) at the wheelset's
 * lateral offset from that rail and its roll; the normal approach (z_touch - (z_w - z_rail)) cos(delta); Hertz
 * normal force with a little damping; Polach creep forces from the longitudinal and lateral creepages.
 *
 * Track frame: x forward, y left, z up. The wheelset's states r, v measure from its static position, found
 * when initialization ends for the load in the inputs (staticHeight, in the table's frame: the wheelset centre
 * at z = 0 touches the undeflected design rails); the rails' states are absolute in that frame.
 *
 * Out-of-round wheels (docs/effects.md): the radius of wheel s at its contact varies by
 *   dr_s = outOfRound.amplitude cos(outOfRound.order theta + outOfRound.phase[s]),  theta' = V/r0,
 * which deepens the normal approach by dr_s cos(delta): periodic excitation at the wheel rotation's harmonics. */
#include <math.h>

#include "contact_mechanics.h"
#include "contact_table.h"
#include "unit.h"

typedef struct {
    double z_touch, delta, radius, kappa_w, kappa_r, kappa_roll, lever_y, lever_z;
} WheelGeometry;

/* bilinear lookup in the table of one side, the lateral offset and the roll clamped to the table (a NaN to its
 * first row: a diverging step is caught when it ends, and must not index outside the table before that) */
static void geometry(int side, double y, double phi, WheelGeometry *g) {
    double fy = (y - CT_Y0) / CT_DY, fp = (phi - CT_PHI0) / CT_DPHI;
    if (!(fy >= 0)) fy = 0;
    if (fy > CT_NY - 1.000001) fy = CT_NY - 1.000001;
    if (!(fp >= 0)) fp = 0;
    if (fp > CT_NPHI - 1.000001) fp = CT_NPHI - 1.000001;
    int i = (int)fy, j = (int)fp;
    double u = fy - i, w = fp - j;
    double c00 = (1 - u) * (1 - w), c10 = u * (1 - w), c01 = (1 - u) * w, c11 = u * w;
#define LOOK(T) (c00 * T[side][i][j] + c10 * T[side][i + 1][j] + c01 * T[side][i][j + 1] + c11 * T[side][i + 1][j + 1])
    g->z_touch = LOOK(CT_Z_TOUCH);
    g->delta = LOOK(CT_DELTA);
    g->radius = LOOK(CT_RADIUS);
    g->kappa_w = LOOK(CT_KAPPA_W);
    g->kappa_r = LOOK(CT_KAPPA_R);
    g->kappa_roll = LOOK(CT_KAPPA_ROLL);
    g->lever_y = LOOK(CT_LEVER_Y);
    g->lever_z = LOOK(CT_LEVER_Z);
#undef LOOK
}

static double combined_modulus(const Instance *inst) {
    return RV(youngsModulus) / (1.0 - RV(poissonRatio) * RV(poissonRatio));
}

fmi2Status unit_calculate_parameters(Instance *inst) {
    REQUIRE_ALL(inst, unit_require_positive, {R_mass, R_inertia_1, R_inertia_2, R_inertia_3, R_speed, R_nominalRadius,
                R_contactHalfDistance, R_rail_mass, R_rail_kz, R_rail_ky, R_youngsModulus,
                R_friction_mu0, R_friction_kA, R_friction_kS, R_integrator_stepSize});
    REQUIRE_ALL(inst, unit_require_nonnegative, {R_rail_cz, R_rail_cy, R_friction_A, R_friction_B, R_contactDamping});
    REQUIRE_ALL(inst, unit_require_finite, {R_gravity, R_outOfRound_phase_1, R_outOfRound_phase_2});
    if (!unit_require_nonnegative(inst, R_outOfRound_amplitude)) return fmi2Error;
    if (IV(outOfRound_order) < 1) {
        unit_error(inst, "Parameter outOfRound.order = %d must be 1 or more.", (int)IV(outOfRound_order));
        return fmi2Error;
    }
    if (!(RV(poissonRatio) >= 0 && RV(poissonRatio) < 0.5)) {
        unit_error(inst, "Parameter poissonRatio = %g must lie in [0, 0.5).", RV(poissonRatio));
        return fmi2Error;
    }
    if (fabs(RV(nominalRadius) - CT_NOMINAL_RADIUS) > 1e-9) {
        unit_error(inst, "Parameter nominalRadius = %g m differs from the %g m the contact table of this build was "
                         "made for: rebuild the unit with that radius.", RV(nominalRadius), CT_NOMINAL_RADIUS);
        return fmi2Error;
    }
    return fmi2OK;
}

typedef struct {
    double y, z, vy, vz; /* the rail's base (irregularity) and its rate */
} RailBase;

static void rail_bases(const Instance *inst, RailBase base[2]) {
    for (int s = 0; s < 2; s++) {
        double sign = s == 0 ? 1.0 : -1.0;
        base[s].y = RV(track_alignment) + sign * 0.5 * RV(track_gauge);
        base[s].z = RV(track_vertical) + sign * 0.5 * RV(track_crossLevel);
        base[s].vy = RV(track_alignmentRate) + sign * 0.5 * RV(track_gaugeRate);
        base[s].vz = RV(track_verticalRate) + sign * 0.5 * RV(track_crossLevelRate);
    }
}

/* The static position for the load in the inputs: the wheelset centred, both rails deflected by the wheel loads. */
void unit_initialize_states(Instance *inst) {
    RailBase base[2];
    rail_bases(inst, base);
    double load = RV(mass) * RV(gravity) - RV(primary_f_3); /* N, down on the track */
    double z = 0.0, yr[2] = {base[0].y, base[1].y}, zr[2] = {base[0].z, base[1].z}, radius = 0.0;
    for (int iteration = 0; iteration < 8; iteration++) {
        double z_side[2];
        radius = 0.0;
        for (int s = 0; s < 2; s++) {
            double sign = s == 0 ? 1.0 : -1.0;
            WheelGeometry g;
            geometry(s, -yr[s], 0.0, &g);
            double N = 0.5 * load / cos(g.delta);
            double C = hertz_force(0.5 * g.kappa_roll, 0.5 * fmax(g.kappa_w + g.kappa_r, 1e-3), combined_modulus(inst),
                                   1.0);
            double approach = pow(N / C, 2.0 / 3.0);
            zr[s] = base[s].z - N * cos(g.delta) / RV(rail_kz);
            yr[s] = base[s].y + sign * N * sin(g.delta) / RV(rail_ky);
            z_side[s] = g.z_touch + zr[s] - approach / cos(g.delta);
            radius += 0.5 * g.radius;
        }
        z = 0.5 * (z_side[0] + z_side[1]);
    }
    RV(staticHeight) = z; /* the states measure from here */
    RV(rollingRadius) = radius;
    RV(r_1) = RV(r_2) = RV(r_3) = 0.0;
    RV(phi_1) = RV(phi_3) = 0.0;
    RV(v_1) = RV(v_2) = RV(v_3) = RV(w_1) = RV(w_3) = 0.0;
    RV(rail_1_y) = yr[0], RV(rail_2_y) = yr[1], RV(rail_1_z) = zr[0], RV(rail_2_z) = zr[1];
    RV(rail_1_vy) = RV(rail_2_vy) = RV(rail_1_vz) = RV(rail_2_vz) = 0.0;
    RV(rotationAngle) = 0.0;
}

void unit_derivatives(Instance *inst) {
    RailBase base[2];
    rail_bases(inst, base);
    /* the spin that rolls the centred wheelset without creep; free rolling, as on a trailer car */
    const double V = RV(speed), spin = V / RV(rollingRadius);
    const double *rail_y[2] = {&RV(rail_1_y), &RV(rail_2_y)};
    const double rz[2] = {RV(rail_1_z), RV(rail_2_z)}, rvy[2] = {RV(rail_1_vy), RV(rail_2_vy)},
                 rvz[2] = {RV(rail_1_vz), RV(rail_2_vz)};
    const PolachParameters polach = {RV(friction_mu0), RV(friction_A), RV(friction_B), RV(friction_kA),
                                     RV(friction_kS)};
    const double G = RV(youngsModulus) / (2.0 * (1.0 + RV(poissonRatio))), Ec = combined_modulus(inst);
    double force[3] = {0, 0, 0}, torque[3] = {0, 0, 0}, on_rail[2][3];
    static const int out[2][8] = {
        {R_wheel_1_N, R_wheel_1_Q, R_wheel_1_Y, R_wheel_1_Fx, R_wheel_1_Fy, R_wheel_1_delta, R_wheel_1_radius,
         R_wheel_1_penetration},
        {R_wheel_2_N, R_wheel_2_Q, R_wheel_2_Y, R_wheel_2_Fx, R_wheel_2_Fy, R_wheel_2_delta, R_wheel_2_radius,
         R_wheel_2_penetration}};

    for (int s = 0; s < 2; s++) {
        double sign = s == 0 ? 1.0 : -1.0;
        WheelGeometry g;
        geometry(s, RV(r_2) - *rail_y[s], RV(phi_1), &g);
        const double lever[3] = {0.0, g.lever_y, g.lever_z};
        /* velocity of the wheel's contact point (translation, roll, yaw; the spin's part is in the creepage) */
        double point_v[3];
        const double w[3] = {RV(w_1), 0.0, RV(w_3)};
        cross3(w, lever, point_v);
        point_v[0] += RV(v_1), point_v[1] += RV(v_2), point_v[2] += RV(v_3);
        const double dv[3] = {point_v[0], point_v[1] - rvy[s], point_v[2] - rvz[s]};
        const double sd = sin(g.delta), cd = cos(g.delta);
        const double n[3] = {0.0, -sign * sd, cd}; /* from the rail into the wheel */
        const double t[3] = {0.0, cd, sign * sd};  /* lateral, in the contact plane */
        /* the wheel's out-of-roundness at its contact: a larger radius, a deeper approach */
        const double order = IV(outOfRound_order), phase = s == 0 ? RV(outOfRound_phase_1) : RV(outOfRound_phase_2);
        const double angle = order * RV(rotationAngle) + phase;
        const double dr = RV(outOfRound_amplitude) * cos(angle);
        const double dr_rate = -RV(outOfRound_amplitude) * order * spin * sin(angle);
        double approach = (g.z_touch + dr - (RV(staticHeight) + RV(r_3) - rz[s])) * cd;
        double approach_rate = -(dv[1] * n[1] + dv[2] * n[2]) + dr_rate * cd;
        double N = 0.0, Fx = 0.0, Fy = 0.0;
        HertzShape shape;
        if (approach > 0 && hertz_shape(0.5 * g.kappa_roll, 0.5 * fmax(g.kappa_w + g.kappa_r, 1e-3), &shape) &&
            Ec > 0) {
            N = hertz_stiffness(&shape, Ec) * approach * sqrt(approach) + RV(contactDamping) * approach_rate;
            if (N < 0) N = 0;
            HertzContact h;
            if (N > 0) {
                hertz_axes(&shape, Ec, N, &h);
                double c11, c22; /* Polach's force along the creepage needs no spin coefficient c23 */
                kalker_coefficients(h.a / h.b, RV(poissonRatio), &c11, &c22, NULL);
                double sx = (dv[0] + V - spin * g.radius) / V;
                double sy = (dv[1] * t[1] + dv[2] * t[2]) / V;
                polach_forces(&polach, N, h.a, h.b, G, c11, c22, V, sx, sy, &Fx, &Fy);
            }
        }
        /* on the wheel: the normal force, and the creep forces against the creepage */
        double f[3];
        for (int k = 0; k < 3; k++) f[k] = N * n[k] - Fy * t[k];
        f[0] -= Fx;
        double m[3];
        cross3(lever, f, m);
        for (int k = 0; k < 3; k++) {
            force[k] += f[k];
            torque[k] += m[k];
            on_rail[s][k] = -f[k];
        }
        const double report[8] = {N, f[2], f[1], Fx, Fy, g.delta, g.radius, approach};
        for (int k = 0; k < 8; k++) inst->s.r[out[s][k]] = report[k];
    }
    const double m = RV(mass), Iy = RV(inertia_2);
    RV(der_r_1) = RV(v_1), RV(der_r_2) = RV(v_2), RV(der_r_3) = RV(v_3);
    RV(der_rotationAngle) = spin;
    RV(der_phi_1) = RV(w_1), RV(der_phi_3) = RV(w_3);
    RV(der_v_1) = (force[0] + RV(primary_f_1)) / m;
    RV(der_v_2) = (force[1] + RV(primary_f_2)) / m;
    RV(der_v_3) = (force[2] + RV(primary_f_3)) / m - RV(gravity);
    /* the spin I_y * V/r0 about y turns with roll and yaw: dL/dt = I_x phi'' x + I_y Omega (-psi', 0, phi') + ... */
    RV(der_w_1) = (torque[0] + RV(primary_t_1) + Iy * spin * RV(w_3)) / RV(inertia_1);
    RV(der_w_3) = (torque[2] + RV(primary_t_3) - Iy * spin * RV(w_1)) / RV(inertia_3);
    /* the rails on their bed */
    const double yr[2] = {RV(rail_1_y), RV(rail_2_y)};
    double *ddy[2] = {&RV(der_rail_1_vy), &RV(der_rail_2_vy)}, *ddz[2] = {&RV(der_rail_1_vz), &RV(der_rail_2_vz)};
    RV(der_rail_1_y) = rvy[0], RV(der_rail_2_y) = rvy[1], RV(der_rail_1_z) = rvz[0], RV(der_rail_2_z) = rvz[1];
    for (int s = 0; s < 2; s++) {
        double Fy = -RV(rail_ky) * (yr[s] - base[s].y) - RV(rail_cy) * (rvy[s] - base[s].vy) + on_rail[s][1];
        double Fz = -RV(rail_kz) * (rz[s] - base[s].z) - RV(rail_cz) * (rvz[s] - base[s].vz) + on_rail[s][2];
        *ddy[s] = Fy / RV(rail_mass);
        *ddz[s] = Fz / RV(rail_mass);
    }
}

void unit_outputs(Instance *inst) {
    /* pitch is not a state: the outputs report it as zero, like its rate; z from the static position */
    RV(phi_2) = 0.0;
    RV(w_2) = 0.0;
    RV(axleBox_a_1) = RV(der_v_1);
    RV(axleBox_a_2) = RV(der_v_2);
    RV(axleBox_a_3) = RV(der_v_3);
}
