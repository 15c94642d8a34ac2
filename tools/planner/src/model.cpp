/* Inverse dynamics by the paper's method (section 3); docs/model.md. */
#include "wmr/planner/model.hpp"

#include <cmath>

namespace wmr {
namespace planner {
namespace {

constexpr double kPi = 3.14159265358979323846;

/* Skew-symmetric matrix: hat(p) q = p x q. */
Mat3 hat(const Vec3 &p)
{
    Mat3 m;
    m << 0.0, -p.z(), p.y(), p.z(), 0.0, -p.x(), -p.y(), p.x(), 0.0;
    return m;
}

double sign_of(double x)
{
    return (x > 0.0) ? 1.0 : ((x < 0.0) ? -1.0 : 0.0);
}

/* Solves a x = y in place for symmetric positive definite a (Z W^-1 Z^T of
 * (3-15): Z has full row rank) by Cholesky, a fixed-size loop: a becomes its
 * factor, y the solution. */
void cholesky_solve(Eigen::Matrix<double, kEquations, kEquations> *a, Eigen::Matrix<double, kEquations, 4> *y)
{
    for (int j = 0; j < kEquations; ++j) {
        double d = (*a)(j, j);
        for (int k = 0; k < j; ++k) {
            d -= (*a)(j, k) * (*a)(j, k);
        }
        (*a)(j, j) = std::sqrt(d);
        for (int i = j + 1; i < kEquations; ++i) {
            double v = (*a)(i, j);
            for (int k = 0; k < j; ++k) {
                v -= (*a)(i, k) * (*a)(j, k);
            }
            (*a)(i, j) = v / (*a)(j, j);
        }
    }
    for (int c = 0; c < 4; ++c) {
        auto x = y->col(c);
        for (int i = 0; i < kEquations; ++i) { /* L z = y */
            for (int k = 0; k < i; ++k) {
                x(i) -= (*a)(i, k) * x(k);
            }
            x(i) /= (*a)(i, i);
        }
        for (int i = kEquations; i-- > 0;) { /* L^T x = z */
            for (int k = i + 1; k < kEquations; ++k) {
                x(i) -= (*a)(k, i) * x(k);
            }
            x(i) /= (*a)(i, i);
        }
    }
}

/* Wheel i's lateral position factor: +1 right (x = +l_a), -1 left. */
double side(int i)
{
    return (i == 0) ? 1.0 : -1.0;
}

/* The wheel frame W_i: turned by pi about z from B, so that its x axis is the
 * spin axis along which a positive wheel speed drives the robot forward, as
 * the drive torque [0 0 0 beta tau 0 0] of (3-4) is written. */
Mat3 r_b_w()
{
    return rot_z(kPi);
}

} // namespace

AffineWrench &AffineWrench::operator+=(const AffineWrench &o)
{
    J += o.J;
    w0 += o.w0;
    return *this;
}

AffineWrench AffineWrench::transformed(const Mat6 &T, bool with_j) const
{
    AffineWrench r;
    if (with_j) {
        r.J.noalias() = T * J;
    }
    r.w0.noalias() = T * w0;
    return r;
}

Mat6 wrench_transform(const Mat3 &r_b_a, const Vec3 &p_in_b)
{
    Mat6 L = Mat6::Zero();
    L.topLeftCorner<3, 3>() = r_b_a;
    L.bottomLeftCorner<3, 3>() = hat(p_in_b) * r_b_a;
    L.bottomRightCorner<3, 3>() = r_b_a;
    return L;
}

Mat6 coupling_matrix(int free_axis, double zeta_free)
{
    Mat6 C = Mat6::Identity();
    C(free_axis, free_axis) = zeta_free; /* (3-10): k_ii = 1 constrained, zeta free */
    return C;
}

Mat3 rot_z(double angle_rad)
{
    const double c = std::cos(angle_rad);
    const double s = std::sin(angle_rad);
    Mat3 r;
    r << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
    return r;
}

BodyMotion path_motion(double kappa_1_m, double dkappa_ds_1_m2, double sdot_m_s, double sddot_m_s2)
{
    BodyMotion m;
    m.v_m_s = sdot_m_s;
    m.w_rad_s = kappa_1_m * sdot_m_s;
    m.a_m_s2 = sddot_m_s2;
    m.alpha_rad_s2 = kappa_1_m * sddot_m_s2 + dkappa_ds_1_m2 * sdot_m_s * sdot_m_s;
    return m;
}

Model::Model(const wmr_robot &robot, const wmr_weights &weights) : robot_(robot), weights_(weights)
{
    /* B is the body's centre of mass; the load stands on the body's top
     * (docs/model.md, "Heights") */
    floor_z_m_ = -robot.com_height_m;
    load_z_m_ = wmr_load_centre_height_m(&robot) - robot.com_height_m;
    for (int i = 0; i < static_cast<int>(WMR_WHEELS); ++i) {
        wheel_pos_[i] = Vec3(side(i) * robot.half_width_m, 0.0, floor_z_m_ + robot.wheel_radius_m);
    }
    const double steer_z = floor_z_m_ + robot.caster_radius_m + robot.caster_z_offset_m;
    steer_pos_[0] = Vec3(0.0, robot.caster_y_offset_m, steer_z);
    steer_pos_[1] = Vec3(0.0, -robot.caster_y_offset_m, steer_z);
    /* what does not depend on the motion or its direction, made once */
    r_w_b_ = r_b_w().transpose();
    spin_free_ = coupling_matrix(3, 0.0);
    load_to_b_ = wrench_transform(Mat3::Identity(), Vec3(0.0, 0.0, load_z_m_));
    for (int i = 0; i < static_cast<int>(WMR_WHEELS); ++i) {
        wheel_to_b_[i] = wrench_transform(r_b_w(), wheel_pos_[i]);
        contact_to_w_[i] = wrench_transform(r_w_b_, Vec3(0.0, 0.0, -robot.wheel_radius_m));
        contact_to_b_[i] = wheel_to_b_[i] * spin_free_ * contact_to_w_[i];
    }
    Wrench contact;
    contact << 0.0, -robot.rolling_coeff, 1.0, robot.rolling_coeff * robot.caster_radius_m, 0.0, 0.0;
    caster_at_h_ = coupling_matrix(3, 0.0) *
                   (wrench_transform(Mat3::Identity(), Vec3(0.0, 0.0, -robot.caster_radius_m)) * contact);
    for (int j = 0; j < kUnknowns; ++j) {
        w_inv_(j) = 1.0 / ((j < 2) ? weights.actuator : weights.contact);
    }
    unit_responses();
}

/* Y's response to each motion term (a, alpha, v, w, v w, w^2): Y minus Y at
 * rest (the friction signs of the context change only the constant). */
void Model::unit_responses()
{
    const Context ctx = context(MotionDirection{});
    const VecY y0 = assemble_y(ctx, BodyMotion{});
    const auto at = [&](double v, double w, double a, double alpha) {
        return VecY(assemble_y(ctx, BodyMotion{v, w, a, alpha}) - y0);
    };
    y_unit_[kUnitA] = at(0.0, 0.0, 1.0, 0.0);
    y_unit_[kUnitAlpha] = at(0.0, 0.0, 0.0, 1.0);
    y_unit_[kUnitV] = at(1.0, 0.0, 0.0, 0.0);
    const VecY w_p = at(0.0, 1.0, 0.0, 0.0), w_m = at(0.0, -1.0, 0.0, 0.0);
    y_unit_[kUnitW] = 0.5 * (w_p - w_m);
    y_unit_[kUnitWW] = 0.5 * (w_p + w_m);
    y_unit_[kUnitVW] = at(1.0, 1.0, 0.0, 0.0) - y_unit_[kUnitV] - y_unit_[kUnitW] - y_unit_[kUnitWW];
}

Context Model::context(const MotionDirection &dir) const
{
    MotionDirection d = dir;
    if (!(std::fabs(d.v) > 0.0) && !(std::fabs(d.w) > 0.0)) {
        d = MotionDirection{};
    }
    Context ctx;
    const double la = robot_.half_width_m;
    for (int i = 0; i < static_cast<int>(WMR_WHEELS); ++i) {
        ctx.wheel_sign[i] = sign_of(d.v + side(i) * la * d.w); /* (2-7) */
    }
    for (int k = 0; k < 2; ++k) {
        /* velocity of the steering axis S_k: v_B + w x p = (-w y_k, v) */
        Vec3 u(-d.w * steer_pos_[k].y(), d.v, 0.0);
        const double n = u.norm();
        ctx.caster_dir[k] = (n > 0.0) ? Vec3(u / n) : Vec3(0.0, 1.0, 0.0);
    }
    return ctx;
}

Context Model::context_of(const BodyMotion &m, const MotionDirection &hint) const
{
    if (std::fabs(m.v_m_s) > 0.0 || std::fabs(m.w_rad_s) > 0.0) {
        return context(MotionDirection{m.v_m_s, m.w_rad_s});
    }
    return context(hint);
}

/* Every element acting on driven wheel i but its contact force (the
 * unknowns: assemble_z), summed at the wheel centre W_i in W_i's axes (= the
 * axle joint A_i). */
Wrench Model::wheel_known(int i, const Context &ctx, const BodyMotion &m) const
{
    const wmr_robot &r = robot_;
    const double s = side(i);
    const double R = r.wheel_radius_m;
    const double la = r.half_width_m;
    /* (3-2) inertia of the wheel: centre acceleration a = a_B + alpha x p +
     * w x (w x p) in B; spin omega_i about x_W, yaw w about z_W; W turns
     * with the body, so d(H)/dt = (I_s alpha_i, I_s omega_i w, I_d alpha) in W
     * (the gyroscopic term of (3-2) for an axisymmetric wheel). */
    const Vec3 p = wheel_pos_[i];
    const Vec3 a_o(-m.w_rad_s * m.v_m_s, m.a_m_s2, 0.0);
    const Vec3 alpha(0.0, 0.0, m.alpha_rad_s2);
    const Vec3 omega(0.0, 0.0, m.w_rad_s);
    const Vec3 a_w_b = a_o + alpha.cross(p) + omega.cross(omega.cross(p));
    const double spin_rad_s = (m.v_m_s + s * la * m.w_rad_s) / R; /* (2-7) */
    const double spin_acc_rad_s2 = (m.a_m_s2 + s * la * m.alpha_rad_s2) / R;
    Wrench sum = Wrench::Zero();
    sum.head<3>() = -r.wheel_mass_kg * (r_w_b_ * a_w_b);
    sum(3) = -r.wheel_spin_kgm2 * spin_acc_rad_s2;
    sum(4) = -r.wheel_spin_kgm2 * spin_rad_s * m.w_rad_s;
    sum(5) = -r.wheel_diam_kgm2 * m.alpha_rad_s2;
    /* (3-3) gravity (z of W is z of F on a flat floor) */
    sum(2) += -r.wheel_mass_kg * r.gravity_m_s2;
    /* (3-4) the drive's Coulomb friction xi_c (Table 1, at the motor)
     * opposing the rotation; the drive torque beta tau_i is an unknown */
    sum(3) += -r.gear_ratio * r.coulomb_nm * ctx.wheel_sign[i];
    return sum;
}

/* Y of (3-14): the known wrenches (inertia, gravity, friction) carried to B
 * as assemble() wrote them, with the transforms made once (constructor). */
VecY Model::assemble_y(const Context &ctx, const BodyMotion &m) const
{
    const wmr_robot &r = robot_;
    const Vec3 a_o(-m.w_rad_s * m.v_m_s, m.a_m_s2, 0.0); /* a_B in B: lateral -w v */
    Wrench body = Wrench::Zero();
    /* (3-1) inertia of the body at its centre of mass B */
    body.head<3>() += -r.body_mass_kg * a_o;
    body(5) += -r.body_izz_kgm2 * m.alpha_rad_s2;
    /* (3-3) gravity of the body */
    body(2) += -r.body_mass_kg * r.gravity_m_s2;
    /* (3-6) viscous friction, mu = xi_v on v_y and xi_v l_a^2 on w_z: the same
     * as xi_v / 2 on each driven wheel's rolling speed (docs/model.md) */
    body(1) += -r.viscous_kg_s * m.v_m_s;
    body(5) += -r.viscous_kg_s * r.half_width_m * r.half_width_m * m.w_rad_s;
    /* (3-1), (3-3) load at its centre, rigidly fixed (C = I), carried by L */
    {
        const Vec3 p(0.0, 0.0, load_z_m_);
        const Vec3 alpha(0.0, 0.0, m.alpha_rad_s2);
        const Vec3 omega(0.0, 0.0, m.w_rad_s);
        const Vec3 a_l = a_o + alpha.cross(p) + omega.cross(omega.cross(p));
        Wrench load = Wrench::Zero();
        load.head<3>() = -r.load_mass_kg * a_l;
        load(2) += -r.load_mass_kg * r.gravity_m_s2;
        load(5) = -r.load_izz_kgm2 * m.alpha_rad_s2;
        const Wrench at_b = load_to_b_ * load;
        body += at_b;
    }
    VecY y;
    for (int i = 0; i < static_cast<int>(WMR_WHEELS); ++i) {
        const Wrench at_a = wheel_known(i, ctx, m);
        /* the wheel's own equilibrium about its spin axis (free axis of A_i) */
        y(6 + i) = -at_a(3);
        /* (3-9): through the axle joint, free spin axis (zeta = 0); the
         * drive's stator reacts on the body: +beta xi_c sgn */
        Wrench to_body = spin_free_ * at_a;
        to_body(3) += r.gear_ratio * r.coulomb_nm * ctx.wheel_sign[i];
        /* (3-11): A_i -> B */
        const Wrench at_b = wheel_to_b_[i] * to_body;
        body += at_b;
    }
    /* (3-12) Newton equilibrium at B; (3-13) N tau_a + F f_e = C_r - M a_B */
    y.head<6>() = -body;
    return y;
}

/* Z of (3-14): the columns of the unknowns carried to B. Wheel i: its
 * contact force (3-5) with the rolling resistance xi_r R sgn on the free
 * rolling axis, C_i -> W_i -> (3-9) -> B in one made-once transform; its
 * drive torque beta tau_i, which acts on the wheel (row 6 + i) and reacts on
 * the body through the stator. Caster k: its normal force with the rolling
 * resistance, carried to the steering joint (caster_column). */
MatZ Model::assemble_z(const Context &ctx) const
{
    const wmr_robot &r = robot_;
    MatZ z = MatZ::Zero();
    for (int i = 0; i < static_cast<int>(WMR_WHEELS); ++i) {
        const int col = (i == 0) ? kFx0 : kFx1, tau = (i == 0) ? kTau0 : kTau1;
        const double roll = r.rolling_coeff * r.wheel_radius_m * ctx.wheel_sign[i];
        const Mat6 &to_b = contact_to_b_[i];
        z.block<6, 1>(0, col) = to_b.col(0);
        z.block<6, 1>(0, col + 1) = to_b.col(1);
        z.block<6, 1>(0, col + 2) = to_b.col(2) + roll * to_b.col(3);
        z.block<6, 1>(0, tau) = -r.gear_ratio * wheel_to_b_[i].col(3);
        const Mat6 &to_w = contact_to_w_[i];
        z(6 + i, col) = to_w(3, 0);
        z(6 + i, col + 1) = to_w(3, 1);
        z(6 + i, col + 2) = to_w(3, 2) + roll * to_w(3, 3);
        z(6 + i, tau) = r.gear_ratio;
    }
    for (int k = 0; k < 2; ++k) {
        z.block<6, 1>(0, (k == 0) ? kNormalFront : kNormalRear) = caster_column(k, ctx);
    }
    return z;
}

/* A caster's normal force carried to B per newton. (3-5), (3-10) for a
 * swivelling caster: the normal axis is constrained (k = 1); the rolling
 * axis is free, coupled to the normal force by zeta = xi_r (rolling
 * resistance); no lateral force (the free steering joint with trail l_g
 * cannot hold one in steady motion); the moment xi_r r N about the axle makes
 * the massless caster wheel's free spin axis carry nothing. (3-7) C_k -> H_k
 * (caster wheel centre) with its free spin axis (3-9): caster_at_h_ (made
 * once); H_k -> S_k: the axle trails l_g behind the steering axis and l_f
 * below; the free swivel about z of S_k (3-9); S_k -> B. */
Wrench Model::caster_column(int k, const Context &ctx) const
{
    const wmr_robot &r = robot_;
    const Vec3 u = ctx.caster_dir[k];
    Mat3 rc;
    rc.col(0) = Vec3(u.y(), -u.x(), 0.0); /* lateral, right of u */
    rc.col(1) = u;                        /* rolling direction */
    rc.col(2) = Vec3(0.0, 0.0, 1.0);
    const Vec3 p_h_in_s(-r.caster_trail_m * u.x(), -r.caster_trail_m * u.y(), -r.caster_z_offset_m);
    const Vec3 f = rc * caster_at_h_.head<3>();
    Vec3 tau = rc * caster_at_h_.tail<3>() + p_h_in_s.cross(f);
    tau.z() = 0.0; /* free swivel */
    Wrench w;
    w.head<3>() = f;
    w.tail<3>() = tau + steer_pos_[k].cross(f);
    return w;
}

System Model::assemble(const Context &ctx, const BodyMotion &m, bool with_z) const
{
    System sys;
    if (with_z) {
        sys.Z = assemble_z(ctx);
    }
    sys.Y = assemble_y(ctx, m);
    return sys;
}

MatP Model::min_norm_operator(const MatZ &Z) const
{
    VecX w_inv;
    for (int j = 0; j < kUnknowns; ++j) {
        w_inv(j) = 1.0 / ((j < 2) ? weights_.actuator : weights_.contact);
    }
    const Eigen::Matrix<double, kUnknowns, kEquations> wzt = w_inv.asDiagonal() * Z.transpose();
    const Eigen::Matrix<double, kEquations, kEquations> a = Z * wzt;
    const Eigen::Matrix<double, kEquations, kEquations> a_inv =
        a.ldlt().solve(Eigen::Matrix<double, kEquations, kEquations>::Identity());
    return wzt * a_inv; /* (3-15) */
}

VecX Model::min_norm(const System &sys) const
{
    return min_norm_operator(sys.Z) * sys.Y;
}

double Model::weighted_norm2(const VecX &X) const
{
    double n = 0.0;
    for (int j = 0; j < kUnknowns; ++j) {
        n += ((j < 2) ? weights_.actuator : weights_.contact) * X(j) * X(j);
    }
    return n;
}

Solution Model::solve(const BodyMotion &m, const MotionDirection &hint) const
{
    Solution sol;
    sol.sys = assemble(context_of(m, hint), m);
    sol.X = min_norm(sol.sys);
    sol.torque_nm[0] = sol.X(kTau0);
    sol.torque_nm[1] = sol.X(kTau1);
    return sol;
}

PathTables Model::path_tables(double kappa_1_m, double dkappa_ds_1_m2) const
{
    /* Z depends on s only (sdot > 0 fixes the signs); Y is linear in
     * (sddot, sdot^2, sdot, 1), so X = P Y splits exactly. With v = sdot,
     * w = kappa sdot, a = sddot, alpha = kappa sddot + dkappa sdot^2 the
     * motion terms of Y (unit responses, constructor) give the first three
     * columns; the last is Y at rest. */
    const Context ctx = context(MotionDirection{1.0, kappa_1_m});
    const double k = kappa_1_m;
    Eigen::Matrix<double, kEquations, 4> y;
    y.col(0) = y_unit_[kUnitA] + k * y_unit_[kUnitAlpha];
    y.col(1) = k * y_unit_[kUnitVW] + (k * k) * y_unit_[kUnitWW] + dkappa_ds_1_m2 * y_unit_[kUnitAlpha];
    y.col(2) = y_unit_[kUnitV] + k * y_unit_[kUnitW];
    y.col(3) = assemble_y(ctx, BodyMotion{});
    /* (3-15) on the four columns: W^-1 Z^T (Z W^-1 Z^T)^-1 y without forming the inverse */
    const MatZ z = assemble_z(ctx);
    const MatP wzt = w_inv_.asDiagonal() * z.transpose();
    Eigen::Matrix<double, kEquations, kEquations> a;
    a.noalias() = z.lazyProduct(wzt);
    cholesky_solve(&a, &y);
    PathTables t;
    t.noalias() = wzt.lazyProduct(y);
    return t;
}

TorqueCoefficients Model::coefficients(double kappa_1_m, double dkappa_ds_1_m2) const
{
    const PathTables t = path_tables(kappa_1_m, dkappa_ds_1_m2);
    TorqueCoefficients tc;
    for (int i = 0; i < static_cast<int>(WMR_WHEELS); ++i) {
        tc.a_nm_s2_m[i] = t(i, 0);
        tc.b_nm_s2_m2[i] = t(i, 1);
        tc.c_nm_s_m[i] = t(i, 2);
        tc.d_nm[i] = t(i, 3);
    }
    return tc;
}

double Model::caster_free_axis_residual(const Context &ctx, const VecX &X) const
{
    const wmr_robot &r = robot_;
    double worst = 0.0;
    for (int k = 0; k < 2; ++k) {
        const Vec3 u = ctx.caster_dir[k];
        Mat3 rc;
        rc.col(0) = Vec3(u.y(), -u.x(), 0.0);
        rc.col(1) = u;
        rc.col(2) = Vec3(0.0, 0.0, 1.0);
        const double n = X((k == 0) ? kNormalFront : kNormalRear);
        Wrench c;
        c << 0.0, -r.rolling_coeff * n, n, r.rolling_coeff * r.caster_radius_m * n, 0.0, 0.0;
        const Wrench at_h = wrench_transform(Mat3::Identity(), Vec3(0.0, 0.0, -r.caster_radius_m)) * c;
        const Vec3 p_h_in_s(-r.caster_trail_m * u.x(), -r.caster_trail_m * u.y(), -r.caster_z_offset_m);
        const Wrench at_s = wrench_transform(rc, p_h_in_s) * at_h;
        worst = std::fmax(worst, std::fmax(std::fabs(at_h(3)), std::fabs(at_s(5))));
    }
    return worst;
}

double Model::yaw_inertia_kgm2() const
{
    const wmr_robot &r = robot_;
    return r.body_izz_kgm2 + r.load_izz_kgm2 +
           2.0 * (r.wheel_diam_kgm2 + r.wheel_mass_kg * r.half_width_m * r.half_width_m);
}

} // namespace planner
} // namespace wmr
