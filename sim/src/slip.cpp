/*
 * The slipping plant (PlantOptions::contact = Contact::kSlipping): the body
 * moves in the floor plane with three velocities (lateral, forward, yaw in B),
 * each driven wheel spins on its own, and the floor's Coulomb friction at the
 * driven wheels is solved at every step. docs/sim.md, "Slip", derives it.
 *
 * One step of h (semi-implicit Euler at the velocity level):
 *   1. the normal forces from the last step's accelerations (contact::support);
 *   2. the free velocities: the drives' torques (the torque-speed envelope at
 *      the motor's speed), friction that is not the floor's, and B's turn over
 *      the step (the world velocity is what is conserved, not B's);
 *   3. the floor's forces from the slips after the step (contact::solve_friction:
 *      stick exactly where the friction circle allows it, slide on it otherwise);
 *   4. the new velocities, then the positions from them.
 * Stick is exact at any step size: no regularisation velocity, no creep.
 */
#include <cmath>

#include "wmr/contact.hpp"
#include "wmr/plant.hpp"

namespace wmr::sim {

namespace {

/* (x, y) turned by the angle a, with the Cayley form of the rotation
 * (orthogonal exactly, angle 2 atan(a / 2): an error of a^3 / 12 rad for the
 * small angles of one step) */
void turn(double a, double *x, double *y)
{
    const double t = 0.5 * a, k = 1.0 / (1.0 + t * t);
    const double c = (1.0 - t * t) * k, s = 2.0 * t * k;
    const double nx = c * *x - s * *y;
    *y = s * *x + c * *y;
    *x = nx;
}

} /* namespace */

/* Forces other than the floor's friction at the driven wheels, at the state
 * of the step's start: fb (in B) and mz on the body, tw on each wheel's spin
 * (drive and friction apart, for the energy account). */
void Plant::slip_external(Ext *e) const
{
    const wmr_robot &r = robot_;
    const double la = r.half_width_m, lc = r.caster_y_offset_m, beta = r.gear_ratio;
    const double vx = vlat_m_s_, vy = x_[V], w = x_[W];
    const double c = std::cos(x_[TH]), s = std::sin(x_[TH]);
    *e = Ext{};
    for (unsigned i = 0; i < 2u; ++i) {
        const double px = (i == 0u) ? la : -la;
        const double fx = -0.5 * r.viscous_kg_s * vx, fy = -0.5 * r.viscous_kg_s * (vy + w * px); /* (3-6) */
        e->fb[0] += fx;
        e->fb[1] += fy;
        e->mz += px * fy;
        const double spin = phid_rad_s_[i];
        e->tw_drive[i] = beta * drive_torque_nm(i, spin);
        e->tw_fric[i] = wheel_friction_nm(i, spin);
    }
    for (unsigned k = 0; k < 2u; ++k) {
        const double py = (k == 0u) ? lc : -lc;
        const double ux = x_[UF + 2u * k], uy = x_[UF + 2u * k + 1u]; /* rolling direction in F */
        const double bx = c * ux + s * uy, by = -s * ux + c * uy;     /* ... in B */
        const double f = caster_resistance_n(k, bx * (vx - w * py) + by * vy);
        e->fb[0] += f * bx;
        e->fb[1] += f * by;
        e->mz -= py * f * bx;
    }
}

/* The normal forces (docs/sim.md, "Normal forces"): the roll and pitch
 * moments of B's acceleration at the masses' heights and of the wheels' spin
 * (gyroscopic in a turn, reaction of their spin-up), from the last step. */
void Plant::slip_support(double t_s)
{
    const wmr_robot &r = robot_;
    const double spin_sum = phid_rad_s_[0] + phid_rad_s_[1];
    const double roll = -mh_kgm_ * accel_b_[0] + r.wheel_spin_kgm2 * spin_sum * x_[W];
    const double pitch = -mh_kgm_ * accel_b_[1] - r.wheel_spin_kgm2 * spin_accel_sum_;
    const contact::Support s =
        contact::support(mass_kg_ * r.gravity_m_s2, roll, pitch, r.half_width_m, r.caster_y_offset_m);
    normal_n_ = s.n;
    min_normal_raw_n_ = s.min_raw_n;
    stats_.min_normal_force_n = std::fmin(stats_.min_normal_force_n, s.min_raw_n);
    for (int k = 0; k < 4; ++k) {
        const bool now = (s.lifted == k);
        if (now && !lifted_[static_cast<size_t>(k)]) {
            ++stats_.lift_events[static_cast<size_t>(k)];
        }
        lifted_[static_cast<size_t>(k)] = now;
    }
    if (s.tipped && !tipped_) {
        tipped_ = true;
        stats_.tip_time_s = t_s;
    }
}

void Plant::slip_step(double h, double t_s)
{
    slip_support(t_s);
    if (tipped_) { /* on its side: nothing rolls any more */
        vlat_m_s_ = x_[V] = x_[W] = phid_rad_s_[0] = phid_rad_s_[1] = 0.0;
        return;
    }
    const wmr_robot &r = robot_;
    const double R = r.wheel_radius_m, la = r.half_width_m, J = r.wheel_spin_kgm2;
    Ext e;
    slip_external(&e);
    slip_casters(h);

    /* 2. free velocities in the frame B takes at the step's end (turned by h w) */
    const double w0 = x_[W], p0[2] = {phid_rad_s_[0], phid_rad_s_[1]};
    double ux0 = vlat_m_s_, uy0 = x_[V]; /* the start velocity, in that frame */
    double fbx = e.fb[0], fby = e.fb[1];
    turn(-h * w0, &ux0, &uy0);
    turn(-h * w0, &fbx, &fby);
    double vx = ux0 + h * fbx / mass_kg_, vy = uy0 + h * fby / mass_kg_;
    const double wf = w0 + h * e.mz / yaw_kgm2_;
    const double pf[2] = {p0[0] + h * (e.tw_drive[0] + e.tw_fric[0]) / J,
                          p0[1] + h * (e.tw_drive[1] + e.tw_fric[1]) / J};

    /* 3. the floor's friction */
    const double s_free[4] = {vx, vy + la * wf - R * pf[0], vx, vy - la * wf - R * pf[1]};
    const double limit[2] = {mu_ * normal_n_[0], mu_ * normal_n_[1]};
    const double *f = fric_n_.data();
    contact::solve_friction(h, delassus_, s_free, limit, fric_n_.data());

    /* 4. new velocities and positions */
    vx += h * (f[0] + f[2]) / mass_kg_;
    vy += h * (f[1] + f[3]) / mass_kg_;
    const double w1 = wf + h * la * (f[1] - f[3]) / yaw_kgm2_;
    const double p1[2] = {pf[0] - h * R * f[1] / J, pf[1] - h * R * f[3] / J};
    const double s_after[4] = {vx, vy + la * w1 - R * p1[0], vx, vy - la * w1 - R * p1[1]};
    const double s_before[4] = {ux0, uy0 + la * w0 - R * p0[0], ux0, uy0 - la * w0 - R * p0[1]};
    accel_b_[0] = (fbx + f[0] + f[2]) / mass_kg_;
    accel_b_[1] = (fby + f[1] + f[3]) / mass_kg_;
    spin_accel_sum_ = (p1[0] + p1[1] - p0[0] - p0[1]) / h;

    /* energy, at the step's mean velocities (then the balance is exact for a
     * consistent scheme: docs/sim.md, "Energy") */
    const double mx = 0.5 * (ux0 + vx), my = 0.5 * (uy0 + vy), mw = 0.5 * (w0 + w1);
    const double mp[2] = {0.5 * (p0[0] + p1[0]), 0.5 * (p0[1] + p1[1])};
    stats_.drive_work_j += h * (e.tw_drive[0] * mp[0] + e.tw_drive[1] * mp[1]);
    stats_.dissipated_j -= h * (fbx * mx + fby * my + e.mz * mw + e.tw_fric[0] * mp[0] + e.tw_fric[1] * mp[1]);
    for (unsigned j = 0; j < 4u; ++j) {
        stats_.dissipated_j -= h * f[j] * 0.5 * (s_before[j] + s_after[j]);
    }
    slip_record(h, s_after);

    x_[TH] += h * w1;
    turn(-h * (w1 - w0), &vx, &vy); /* into B at its end heading */
    const double c = std::cos(x_[TH]), s = std::sin(x_[TH]);
    x_[X] += h * (c * vx - s * vy);
    x_[Y] += h * (s * vx + c * vy);
    x_[PHI0] += h * p1[0];
    x_[PHI0 + 1u] += h * p1[1];
    vlat_m_s_ = vx;
    x_[V] = vy;
    x_[W] = w1;
    phid_rad_s_[0] = p1[0];
    phid_rad_s_[1] = p1[1];
}

/* The free casters' rolling directions follow their steering axes' velocity
 * (docs/sim.md, "Casters"), explicit Euler at the step's start. */
void Plant::slip_casters(double h)
{
    const double c = std::cos(x_[TH]), s = std::sin(x_[TH]);
    const double lc = robot_.caster_y_offset_m, w = x_[W];
    for (unsigned k = 0; k < 2u; ++k) {
        const double py = (k == 0u) ? lc : -lc;
        const double bx = vlat_m_s_ - w * py, by = x_[V];        /* steering axis velocity in B */
        const double vx = c * bx - s * by, vy = s * bx + c * by; /* ... in F */
        const size_t ui = UF + 2u * k;
        const double nx = -x_[ui + 1u], ny = x_[ui];
        const double alphadot = (nx * vx + ny * vy) / robot_.caster_trail_m;
        x_[ui] += h * alphadot * nx;
        x_[ui + 1u] += h * alphadot * ny;
    }
    renormalise_casters();
}

/* Slip, friction used and the floor's dissipation of the step. */
void Plant::slip_record(double h, const double s_after[4])
{
    const double *f = fric_n_.data();
    bool grip = true;
    for (unsigned i = 0; i < 2u; ++i) {
        const double sx = s_after[2u * i], sy = s_after[2u * i + 1u];
        slip_m_s_[i] = std::sqrt(sx * sx + sy * sy);
        grip = grip && slip_m_s_[i] <= kGripSlip_m_s;
        stats_.peak_slip_m_s[i] = std::fmax(stats_.peak_slip_m_s[i], slip_m_s_[i]);
        stats_.slip_distance_m[i] += h * slip_m_s_[i];
        stats_.slip_dissipated_j -= h * (f[2u * i] * sx + f[2u * i + 1u] * sy);
    }
    const double n[2] = {normal_n_[0], normal_n_[1]};
    if (grip) {
        const std::array<double, 2> u = contact::least_friction_used(f, n);
        used_[0] = u[0];
        used_[1] = u[1];
    } else {
        for (unsigned i = 0; i < 2u; ++i) {
            used_[i] = n[i] > 0.0 ? std::sqrt(f[2u * i] * f[2u * i] + f[2u * i + 1u] * f[2u * i + 1u]) / n[i] : 0.0;
        }
    }
    for (unsigned i = 0; i < 2u; ++i) {
        stats_.peak_friction_used[i] = std::fmax(stats_.peak_friction_used[i], used_[i]);
    }
}

} /* namespace wmr::sim */
