/*
 * The plant of sim/include/wmr/plant.hpp. docs/sim.md derives what is coded
 * here; this file depends on wmr/params.h (parameters) and Eigen only.
 */
#include "wmr/plant.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstddef>
#include <iterator>
#include <stdexcept>

#include <Eigen/Dense>

namespace wmr::sim {

namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kPi = 3.141592653589793238462643383279;

/* Generalised coordinates q = (x, y, theta, phi_0, phi_1): 5; admissible
 * velocities nu = (v, w): 2. */
using Mat52 = Eigen::Matrix<double, 5, 2>;
using Vec5 = Eigen::Matrix<double, 5, 1>;
using Mat2 = Eigen::Matrix2d;

uint64_t splitmix64(uint64_t *s)
{
    uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

uint64_t rotl(uint64_t x, int k)
{
    return (x << k) | (x >> (64 - k));
}

bool finite(double v)
{
    return std::isfinite(v);
}

/* Add a force f (in F) acting on the body at r (from B's origin, in F) to the
 * generalised forces of (x, y, theta). */
void add_body_force(Vec5 *q, double rx, double ry, double fx, double fy)
{
    (*q)(0) += fx;
    (*q)(1) += fy;
    (*q)(2) += rx * fy - ry * fx;
}

double wrap_pi(double a)
{
    double r = std::fmod(a + kPi, kTwoPi);
    if (r < 0.0) {
        r += kTwoPi;
    }
    return r - kPi;
}

/* The reduced mass matrix S(theta)^T M S(theta) of the projection (docs/sim.md). */
Mat2 reduced_mass(double theta, double mass_kg, double yaw_kgm2, double spin_kgm2, double R, double la)
{
    Mat52 S;
    S << -std::sin(theta), 0.0, std::cos(theta), 0.0, 0.0, 1.0, 1.0 / R, la / R, 1.0 / R, -la / R;
    Vec5 mdiag;
    mdiag << mass_kg, mass_kg, yaw_kgm2, spin_kgm2, spin_kgm2;
    return S.transpose() * mdiag.asDiagonal() * S;
}

int fail(std::string *err, const char *field, double value, const char *what)
{
    if (err != nullptr) {
        char buf[256];
        std::snprintf(buf, sizeof buf, "plant: field '%s': value %.10g: %s", field, value, what);
        *err = buf;
    }
    return -EINVAL;
}

} /* namespace */

int Plant::validate(const wmr_params &p, const PlantOptions &o, std::string *err)
{
    const wmr_robot &r = p.robot;
    struct Pos {
        const char *name;
        double v;
    };
    const Pos positive[] = {
        {"robot.half_width_m", r.half_width_m},
        {"robot.caster_y_offset_m", r.caster_y_offset_m},
        {"robot.caster_trail_m", r.caster_trail_m},
        {"robot.wheel_radius_m", r.wheel_radius_m},
        {"robot.body_mass_kg", r.body_mass_kg},
        {"robot.wheel_mass_kg", r.wheel_mass_kg},
        {"robot.gear_ratio", r.gear_ratio},
        {"robot.body_izz_kgm2", r.body_izz_kgm2},
        {"robot.wheel_spin_kgm2", r.wheel_spin_kgm2},
        {"robot.tau_max_nm", r.tau_max_nm},
        {"robot.gravity_m_s2", r.gravity_m_s2},
        {"options.coulomb_smoothing_rad_s", o.coulomb_smoothing_rad_s},
        {"options.rolling_smoothing_m_s", o.rolling_smoothing_m_s},
    };
    const Pos *const bad_pos = std::find_if(std::begin(positive), std::end(positive),
                                            [](const Pos &f) { return !(finite(f.v) && f.v > 0.0); });
    if (bad_pos != std::end(positive)) {
        return fail(err, bad_pos->name, bad_pos->v, "must be finite and > 0");
    }
    const Pos nonneg[] = {
        {"robot.body_height_m", r.body_height_m},
        {"robot.load_height_m", r.load_height_m},
        {"robot.com_height_m", r.com_height_m},
        {"robot.load_mass_kg", r.load_mass_kg},
        {"robot.viscous_kg_s", r.viscous_kg_s},
        {"robot.coulomb_nm", r.coulomb_nm},
        {"robot.rolling_coeff", r.rolling_coeff},
        {"robot.load_izz_kgm2", r.load_izz_kgm2},
        {"robot.wheel_diam_kgm2", r.wheel_diam_kgm2},
        {"options.encoder_noise_counts", o.encoder_noise_counts},
        {"options.velocity_noise_rad_s", o.velocity_noise_rad_s},
    };
    const Pos *const bad_nonneg =
        std::find_if(std::begin(nonneg), std::end(nonneg), [](const Pos &f) { return !(finite(f.v) && f.v >= 0.0); });
    if (bad_nonneg != std::end(nonneg)) {
        return fail(err, bad_nonneg->name, bad_nonneg->v, "must be finite and >= 0");
    }
    if (!(finite(r.tau_min_nm) && r.tau_min_nm < 0.0)) {
        return fail(err, "robot.tau_min_nm", r.tau_min_nm, "must be finite and < 0");
    }
    if (!finite(o.floor_friction)) {
        return fail(err, "options.floor_friction", o.floor_friction, "must be finite (< 0: the configuration's)");
    }
    if (o.contact != Contact::kRolling && o.contact != Contact::kSlipping) {
        return fail(err, "options.contact", static_cast<double>(o.contact), "must be kRolling or kSlipping");
    }
    if (p.drive.encoder_counts_per_rev <= 0) {
        return fail(err, "drive.encoder_counts_per_rev", p.drive.encoder_counts_per_rev, "must be > 0");
    }
    if (o.substeps < 1 || o.substeps > 10000) {
        return fail(err, "options.substeps", o.substeps, "must be in [1, 10000]");
    }
    if (!(finite(o.uncertainty_percent) && o.uncertainty_percent > -50.0 && o.uncertainty_percent < 100.0)) {
        return fail(err, "options.uncertainty_percent", o.uncertainty_percent, "must be in (-50, 100)");
    }
    const Pos fin[] = {
        {"options.initial_pose.x_m", o.initial_pose.x_m},
        {"options.initial_pose.y_m", o.initial_pose.y_m},
        {"options.initial_pose.theta_rad", o.initial_pose.theta_rad},
        {"options.initial_speed_m_s", o.initial_speed_m_s},
        {"options.initial_yaw_rate_rad_s", o.initial_yaw_rate_rad_s},
        {"options.initial_swivel_rad[0]", o.initial_swivel_rad[0]},
        {"options.initial_swivel_rad[1]", o.initial_swivel_rad[1]},
    };
    const Pos *const bad_fin = std::find_if(std::begin(fin), std::end(fin), [](const Pos &f) { return !finite(f.v); });
    if (bad_fin != std::end(fin)) {
        return fail(err, bad_fin->name, bad_fin->v, "must be finite");
    }
    return 0;
}

Plant::Plant(const wmr_params &params, const PlantOptions &options)
{
    std::string err;
    if (validate(params, options, &err) != 0) {
        throw std::invalid_argument(err);
    }
    opt_ = options;
    drive_ = params.drive;
    robot_ = params.robot;

    /* Modelling uncertainty: the plant is not the robot the controller was
     * configured for. */
    uint64_t us = options.seed ^ 0x5eed0f0ddba11ull; /* own stream: noise draws do not shift */
    auto factor = [&]() {
        const double p = options.uncertainty_percent / 100.0;
        if (!options.random_uncertainty_signs) {
            return 1.0 + p;
        }
        return (splitmix64(&us) >> 63) != 0u ? 1.0 + std::fabs(p) : 1.0 - std::fabs(p);
    };
    // cppcheck-suppress constVariable ; the array is const already and the values are written through it
    double *const scaled[] = {&robot_.body_mass_kg,    &robot_.wheel_mass_kg, &robot_.load_mass_kg,
                              &robot_.body_izz_kgm2,   &robot_.load_izz_kgm2, &robot_.wheel_spin_kgm2,
                              &robot_.wheel_diam_kgm2, &robot_.viscous_kg_s,  &robot_.coulomb_nm,
                              &robot_.rolling_coeff};
    for (double *v : scaled) {
        *v *= factor();
    }
    if (!options.friction) {
        robot_.viscous_kg_s = 0.0;
        robot_.coulomb_nm = 0.0;
        robot_.rolling_coeff = 0.0;
    }

    const wmr_robot &r = robot_;
    mass_kg_ = r.body_mass_kg + r.load_mass_kg + 2.0 * r.wheel_mass_kg;
    /* body and load centred on B's z axis; wheels at x = +-l_a */
    yaw_kgm2_ = r.body_izz_kgm2 + r.load_izz_kgm2 +
                2.0 * (r.wheel_diam_kgm2 + r.wheel_mass_kg * r.half_width_m * r.half_width_m);
    /* heights (docs/sim.md): body centre of mass at com_height, load centre
     * on the body's top (params.h), wheel centres at R */
    mh_kgm_ = r.body_mass_kg * r.com_height_m + r.load_mass_kg * wmr_load_centre_height_m(&r) +
              2.0 * r.wheel_mass_kg * r.wheel_radius_m;

    /* The translational block of M is isotropic (m I_2) and the wheel rows of S
     * are constant, so S^T M S does not depend on q: computed and inverted
     * once. Checked here at other headings, so a change of the model that
     * breaks it cannot go unnoticed. */
    const Mat2 mr = reduced_mass(0.0, mass_kg_, yaw_kgm2_, r.wheel_spin_kgm2, r.wheel_radius_m, r.half_width_m);
    for (double th : {0.7, 2.0, -2.9}) {
        const Mat2 d = reduced_mass(th, mass_kg_, yaw_kgm2_, r.wheel_spin_kgm2, r.wheel_radius_m, r.half_width_m) - mr;
        if (d.norm() > 1e-12 * mr.norm()) {
            throw std::logic_error("plant: S^T M S depends on theta; the constant inverse is invalid");
        }
    }
    const Mat2 mi = mr.inverse();
    mr_inv_[0] = mi(0, 0);
    mr_inv_[1] = mi(0, 1);
    mr_inv_[2] = mi(1, 0);
    mr_inv_[3] = mi(1, 1);

    uint64_t s = options.seed;
    std::generate(std::begin(rng_), std::end(rng_), [&s] { return splitmix64(&s); }); // in order, as before

    x_.fill(0.0);
    x_[X] = options.initial_pose.x_m;
    x_[Y] = options.initial_pose.y_m;
    x_[TH] = options.initial_pose.theta_rad;
    x_[V] = options.initial_speed_m_s;
    x_[W] = options.initial_yaw_rate_rad_s;
    for (size_t k = 0; k < 2u; ++k) {
        const double al = options.initial_pose.theta_rad + options.initial_swivel_rad[k];
        x_[UF + 2u * k] = -std::sin(al);
        x_[UF + 2u * k + 1u] = std::cos(al);
    }
    /* kSlipping: the wheels start rolling with the body, on the floor's coefficient */
    mu_ = options.floor_friction >= 0.0 ? options.floor_friction : params.robot.friction_coeff;
    stats_.floor_friction = mu_;
    delassus_.d_lat = 1.0 / mass_kg_;
    delassus_.d_lon = 1.0 / mass_kg_ + r.half_width_m * r.half_width_m / yaw_kgm2_ +
                      r.wheel_radius_m * r.wheel_radius_m / r.wheel_spin_kgm2;
    delassus_.d_cross = 1.0 / mass_kg_ - r.half_width_m * r.half_width_m / yaw_kgm2_;
    for (unsigned i = 0; i < 2u; ++i) {
        phid_rad_s_[i] = (x_[V] + (i == 0u ? 1.0 : -1.0) * r.half_width_m * x_[W]) / r.wheel_radius_m;
    }
    if (opt_.contact == Contact::kSlipping) {
        stats_.min_normal_force_n = 0.25 * mass_kg_ * r.gravity_m_s2;
        slip_support(0.0);
    } else {
        State d{};
        derivative(x_, &d); /* fills the normal forces */
    }
    sample_sensors();
}

double Plant::smooth_sign(double x, double eps)
{
    return x / std::sqrt(x * x + eps * eps);
}

double Plant::wheel_friction_nm(unsigned i, double spin_rad_s) const
{
    const wmr_robot &r = robot_;
    const double beta = r.gear_ratio, R = r.wheel_radius_m;
    return -beta * r.coulomb_nm * smooth_sign(beta * spin_rad_s, opt_.coulomb_smoothing_rad_s) -
           r.rolling_coeff * normal_n_[i & 1u] * R * smooth_sign(R * spin_rad_s, opt_.rolling_smoothing_m_s);
}

double Plant::caster_resistance_n(unsigned k, double rolling_m_s) const
{
    return -robot_.rolling_coeff * normal_n_[2u + (k & 1u)] * smooth_sign(rolling_m_s, opt_.rolling_smoothing_m_s);
}

void Plant::renormalise_casters()
{
    for (size_t ui = UF; ui <= UR; ui += 2u) {
        const double len = std::sqrt(x_[ui] * x_[ui] + x_[ui + 1u] * x_[ui + 1u]);
        x_[ui] /= len;
        x_[ui + 1u] /= len;
    }
}

double Plant::drive_torque_nm(unsigned i, double wheel_rad_s) const
{
    double lo = 0.0, hi = 0.0;
    wmr_motor_torque_range(&robot_, robot_.gear_ratio * wheel_rad_s, &lo, &hi);
    return std::fmin(std::fmax(tau_nm_[i & 1u], lo), hi);
}

uint64_t Plant::next_u64()
{
    /* xoshiro256** (Blackman & Vigna) */
    const uint64_t result = rotl(rng_[1] * 5u, 7) * 9u;
    const uint64_t t = rng_[1] << 17;
    rng_[2] ^= rng_[0];
    rng_[3] ^= rng_[1];
    rng_[1] ^= rng_[2];
    rng_[0] ^= rng_[3];
    rng_[2] ^= t;
    rng_[3] = rotl(rng_[3], 45);
    return result;
}

double Plant::gauss()
{
    /* Box-Muller; libm only, so the same seed gives the same numbers. */
    if (have_spare_) {
        have_spare_ = false;
        return spare_;
    }
    const double u1 = (static_cast<double>(next_u64() >> 11) + 1.0) * 0x1.0p-53; /* (0, 1] */
    const double u2 = static_cast<double>(next_u64() >> 11) * 0x1.0p-53;         /* [0, 1) */
    const double rad = std::sqrt(-2.0 * std::log(u1));
    spare_ = rad * std::sin(kTwoPi * u2);
    have_spare_ = true;
    return rad * std::cos(kTwoPi * u2);
}

void Plant::apply_torque(const double tau_motor_nm[2])
{
    for (unsigned i = 0; i < 2u; ++i) {
        const double t = tau_motor_nm[i];
        tau_nm_[i] = finite(t) ? t : 0.0;
        const double applied = drive_torque_nm(i, wheel_speed_true_rad_s(i));
        clamped_[i] = !finite(t) || applied < t || applied > t;
        if (clamped_[i]) {
            ++clamp_count_;
        }
    }
}

/*
 * Reduced equations of motion by projection onto the admissible velocities
 * (docs/sim.md): q = (x, y, theta, phi_0, phi_1), qdot = S(q) nu with
 * nu = (v, w), M the (constant, diagonal) generalised mass matrix, Q the
 * generalised forces. The constraint forces (no lateral slip, rolling) do no
 * work on admissible velocities, so S^T removes them:
 *     S^T M S nudot + S^T M Sdot nu = S^T Q.
 * Casters are massless; their absolute rolling direction alpha_k follows the
 * no-lateral-slip condition alphadot_k = (n_k . v_S,k) / l_g, integrated as
 * the unit vector u_k: udot_k = alphadot_k n_k, n_k = du/dalpha = (-u_y, u_x).
 */
void Plant::derivative(const State &s, State *ds)
{
    const wmr_robot &r = robot_;
    const double R = r.wheel_radius_m;
    const double la = r.half_width_m;
    const double lc = r.caster_y_offset_m;
    const double beta = r.gear_ratio;
    const double c = std::cos(s[TH]);
    const double sn = std::sin(s[TH]); /* the compiler fuses these into one sincos */
    const double v = s[V];
    const double w = s[W];

    /* qdot = S nu; the columns of S: s_v = (-sin th, cos th, 0, 1/R, 1/R),
     * s_w = (0, 0, 1, l_a/R, -l_a/R) */
    const double qdot[5] = {-sn * v, c * v, w, (v + la * w) / R, (v - la * w) / R};
    /* Sdot nu = (-cos th w v, -sin th w v, 0, 0, 0); M diag(m, m, I_z, I_s, I_s) */
    const double m_sdot_nu[5] = {-mass_kg_ * c * w * v, -mass_kg_ * sn * w * v, 0.0, 0.0, 0.0};

    /* unit vectors of B in F */
    const double ex_x = c, ex_y = sn;  /* body x (right) */
    const double ey_x = -sn, ey_y = c; /* body y (forward) */
    /* velocity in F of the body point (px, py) given in B */
    auto point_velocity = [&](double px, double py, double *vx, double *vy) {
        const double bx = -w * py; /* in B */
        const double by = v + w * px;
        *vx = bx * ex_x + by * ey_x;
        *vy = bx * ex_y + by * ey_y;
    };

    /* normal forces: min-norm static split (W/4 each) + lateral transfer from
     * the centripetal acceleration and the wheels' gyroscopic moment */
    const double weight_n = mass_kg_ * r.gravity_m_s2;
    const double dn = (mh_kgm_ * v * w + r.wheel_spin_kgm2 * (qdot[3] + qdot[4]) * w) / la;
    min_normal_raw_n_ = 0.25 * weight_n - 0.5 * std::fabs(dn);
    normal_n_[0] = std::fmax(0.0, 0.25 * weight_n + 0.5 * dn);
    normal_n_[1] = std::fmax(0.0, 0.25 * weight_n - 0.5 * dn);
    normal_n_[2] = 0.25 * weight_n;
    normal_n_[3] = 0.25 * weight_n;

    /* generalised forces Q on (x, y, theta, phi_0, phi_1) */
    Vec5 Q = Vec5::Zero();
    for (unsigned i = 0; i < 2u; ++i) {
        const double phid = qdot[3u + i];
        /* drive (3-3), Coulomb at the motor, rolling resistance */
        Q(3 + static_cast<Eigen::Index>(i)) = beta * drive_torque_nm(i, phid) + wheel_friction_nm(i, phid);
        /* viscous friction of the body, half at each axle point */
        const double px = (i == 0u) ? la : -la;
        double vx = 0.0, vy = 0.0;
        point_velocity(px, 0.0, &vx, &vy);
        add_body_force(&Q, px * ex_x, px * ex_y, -0.5 * r.viscous_kg_s * vx, -0.5 * r.viscous_kg_s * vy);
    }
    for (size_t k = 0; k < 2u; ++k) {
        const double py = (k == 0u) ? lc : -lc;
        double vx = 0.0, vy = 0.0;
        point_velocity(0.0, py, &vx, &vy);
        const size_t ui = UF + 2u * k;
        const double ux = s[ui], uy = s[ui + 1u]; /* rolling direction */
        const double nx = -uy, ny = ux;           /* d u / d alpha */
        const double alphadot = (nx * vx + ny * vy) / r.caster_trail_m;
        (*ds)[ui] = alphadot * nx;
        (*ds)[ui + 1u] = alphadot * ny;
        /* a free caster carries force only along its rolling direction */
        const double f = caster_resistance_n(static_cast<unsigned>(k), ux * vx + uy * vy);
        add_body_force(&Q, py * ey_x, py * ey_y, f * ux, f * uy);
    }

    /* reduced equations: (S^T M S) nudot = S^T (Q - M Sdot nu); S^T M S is
     * constant here (see the constructor): its inverse is computed once */
    const double rhs_v = -sn * (Q(0) - m_sdot_nu[0]) + c * (Q(1) - m_sdot_nu[1]) + (Q(3) + Q(4)) / R;
    const double rhs_w = Q(2) - m_sdot_nu[2] + la * (Q(3) - Q(4)) / R;

    (*ds)[X] = qdot[0];
    (*ds)[Y] = qdot[1];
    (*ds)[TH] = qdot[2];
    (*ds)[PHI0] = qdot[3];
    (*ds)[PHI1] = qdot[4];
    (*ds)[V] = mr_inv_[0] * rhs_v + mr_inv_[1] * rhs_w;
    (*ds)[W] = mr_inv_[2] * rhs_v + mr_inv_[3] * rhs_w;
}

void Plant::advance(double dt_s)
{
    if (!(finite(dt_s) && dt_s > 0.0)) {
        return;
    }
    const double h = dt_s / static_cast<double>(opt_.substeps);
    for (int n = 0; n < opt_.substeps; ++n) {
        if (opt_.contact == Contact::kSlipping) {
            slip_step(h, t_s_ + n * h);
        } else {
            advance_rolling(h);
        }
    }
    t_s_ += dt_s;
    if (opt_.contact == Contact::kRolling) {
        State k1{};
        derivative(x_, &k1); /* normal forces of the final state */
    }
    sample_sensors();
}

/* One classical RK4 step of the no-slip reduced equations. */
void Plant::advance_rolling(double h)
{
    State k1{}, k2{}, k3{}, k4{}, tmp{};
    derivative(x_, &k1);
    for (size_t j = 0; j < x_.size(); ++j) {
        tmp[j] = x_[j] + 0.5 * h * k1[j];
    }
    derivative(tmp, &k2);
    for (size_t j = 0; j < x_.size(); ++j) {
        tmp[j] = x_[j] + 0.5 * h * k2[j];
    }
    derivative(tmp, &k3);
    for (size_t j = 0; j < x_.size(); ++j) {
        tmp[j] = x_[j] + h * k3[j];
    }
    derivative(tmp, &k4);
    for (size_t j = 0; j < x_.size(); ++j) {
        x_[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    }
    renormalise_casters();
}

void Plant::sample_sensors()
{
    const double cpr = static_cast<double>(drive_.encoder_counts_per_rev);
    for (unsigned i = 0; i < 2u; ++i) {
        const double motor_rad = robot_.gear_ratio * x_[PHI0 + i];
        double counts = std::floor(motor_rad / kTwoPi * cpr);
        if (opt_.encoder_noise_counts > 0.0) {
            counts += std::nearbyint(opt_.encoder_noise_counts * gauss());
        }
        /* int32 wrap-around, as a drive's 0x6064 does */
        const int64_t n = static_cast<int64_t>(std::fmod(counts, 4294967296.0));
        enc_counts_[i] = static_cast<int32_t>(static_cast<uint32_t>(static_cast<uint64_t>(n)));
        double vel = wheel_speed_true_rad_s(i);
        if (opt_.velocity_noise_rad_s > 0.0) {
            vel += opt_.velocity_noise_rad_s * gauss();
        }
        vel_meas_rad_s_[i] = vel;
    }
}

int32_t Plant::encoder_counts(unsigned i) const
{
    return enc_counts_[i & 1u];
}

double Plant::wheel_velocity_rad_s(unsigned i) const
{
    return vel_meas_rad_s_[i & 1u];
}

int32_t Plant::motor_velocity_counts_s(unsigned i) const
{
    const double c =
        vel_meas_rad_s_[i & 1u] * robot_.gear_ratio * static_cast<double>(drive_.encoder_counts_per_rev) / kTwoPi;
    const double lim = 2147483647.0;
    return static_cast<int32_t>(std::nearbyint(std::fmax(-lim, std::fmin(lim, c))));
}

Pose Plant::pose() const
{
    Pose p;
    p.x_m = x_[X];
    p.y_m = x_[Y];
    p.theta_rad = x_[TH];
    return p;
}

double Plant::speed_m_s() const
{
    return x_[V];
}

double Plant::yaw_rate_rad_s() const
{
    return x_[W];
}

double Plant::wheel_angle_rad(unsigned i) const
{
    return x_[PHI0 + (i & 1u)];
}

double Plant::wheel_speed_true_rad_s(unsigned i) const
{
    if (opt_.contact == Contact::kSlipping) {
        return phid_rad_s_[i & 1u];
    }
    const double la = robot_.half_width_m;
    return ((i & 1u) == 0u ? x_[V] + la * x_[W] : x_[V] - la * x_[W]) / robot_.wheel_radius_m;
}

double Plant::caster_swivel_rad(unsigned k) const
{
    const size_t ui = UF + 2u * (k & 1u);
    return wrap_pi(std::atan2(-x_[ui], x_[ui + 1u]) - x_[TH]);
}

double Plant::kinetic_energy_j() const
{
    if (opt_.contact == Contact::kSlipping) { /* every velocity its own, massless casters */
        const double spin = phid_rad_s_[0] * phid_rad_s_[0] + phid_rad_s_[1] * phid_rad_s_[1];
        return 0.5 * (mass_kg_ * (vlat_m_s_ * vlat_m_s_ + x_[V] * x_[V]) + yaw_kgm2_ * x_[W] * x_[W] +
                      robot_.wheel_spin_kgm2 * spin);
    }
    /* 1/2 nu^T (S^T M S) nu, massless casters */
    const double R = robot_.wheel_radius_m;
    const double la = robot_.half_width_m;
    const double m_v = mass_kg_ + 2.0 * robot_.wheel_spin_kgm2 / (R * R);
    const double i_w = yaw_kgm2_ + 2.0 * robot_.wheel_spin_kgm2 * la * la / (R * R);
    return 0.5 * (m_v * x_[V] * x_[V] + i_w * x_[W] * x_[W]);
}

double Plant::applied_torque_nm(unsigned i) const
{
    return drive_torque_nm(i, wheel_speed_true_rad_s(i));
}

bool Plant::clamped(unsigned i) const
{
    return clamped_[i & 1u];
}

} /* namespace wmr::sim */
