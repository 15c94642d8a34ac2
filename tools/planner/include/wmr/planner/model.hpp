/*
 * Inverse dynamics of the four-wheeled, two-d.o.f. robot by the method of
 * Kim & Moon (2003), section 3: force/torque elements as 6-vectors [f; tau]
 * (3-1..3-6), each in its own frame; propagation to the body frame B through
 * 6x6 wrench transforms L (3-7) and friction coupling matrices C = [k_ij]
 * (3-9, 3-10); superposition and Newton equilibrium (3-12), collected into
 * N tau_a + F f_e + M a_B = C_r (3-13), i.e. Z X = Y (3-14), solved by the
 * weighted minimum-norm solution X = W^-1 Z^T (Z W^-1 Z^T)^-1 Y (3-15).
 * docs/model.md derives every element and lists the deviations from the
 * printed equations.
 *
 * Frames: B at the body's centre of mass, y forward, x right, z up; the floor
 * is the plane z = -l_bh. Wheel 0 is the right driven wheel (x = +l_a).
 *
 * Unknowns X (kUnknowns = 10):
 *   0, 1  motor torques tau_0, tau_1 [N m]                (tau_a)
 *   2..4  right driven-wheel contact force f_x, f_y, f_z [N] in C_0 (axes of B)
 *   5..7  left driven-wheel contact force f_x, f_y, f_z [N] in C_1
 *   8, 9  normal force of the front and of the rear caster [N]
 * Equations (kEquations = 8): the six of (3-12) for the body at B, then the
 * equilibrium of each driven wheel about its spin axis (the free axis of the
 * axle joint).
 *
 * Thread safe (const methods, no shared state), no I/O. O(1) per call.
 */
#ifndef WMR_PLANNER_MODEL_HPP
#define WMR_PLANNER_MODEL_HPP

#include <array>

#include <Eigen/Dense>

#include "wmr/params.h"

namespace wmr {
namespace planner {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Wrench = Eigen::Matrix<double, 6, 1>; /* [f_x f_y f_z tau_x tau_y tau_z] */
using Mat6 = Eigen::Matrix<double, 6, 6>;

constexpr int kUnknowns = 10;
constexpr int kEquations = 8;
using VecX = Eigen::Matrix<double, kUnknowns, 1>;
using VecY = Eigen::Matrix<double, kEquations, 1>;
using MatZ = Eigen::Matrix<double, kEquations, kUnknowns>;
using MatP = Eigen::Matrix<double, kUnknowns, kEquations>;

/* Indices into X. */
enum Unknown : int {
    kTau0 = 0,
    kTau1 = 1,
    kFx0 = 2,
    kFy0 = 3,
    kFz0 = 4,
    kFx1 = 5,
    kFy1 = 6,
    kFz1 = 7,
    kNormalFront = 8,
    kNormalRear = 9,
};

/* A wrench that is affine in the unknowns: w = J X + w0. Every element is one;
 * propagation multiplies both parts by the same L or C. */
struct AffineWrench {
    Eigen::Matrix<double, 6, kUnknowns> J = Eigen::Matrix<double, 6, kUnknowns>::Zero();
    Wrench w0 = Wrench::Zero();

    AffineWrench &operator+=(const AffineWrench &o);
    /* T J, T w0; with_j = false carries w0 only (J left zero). */
    AffineWrench transformed(const Mat6 &T, bool with_j = true) const;
};

/* The L of (3-7): carries a wrench given in frame A (origin at p_in_b, axes
 * R_b_a in B) to the origin and axes of B: f_B = R f, tau_B = R tau + p x R f. */
Mat6 wrench_transform(const Mat3 &r_b_a, const Vec3 &p_in_b);

/* The friction coupling matrix C = [k_ij] of (3-10) of a joint: identity on the
 * constrained axes, the coupling zeta_free on the one free axis (0..5). */
Mat6 coupling_matrix(int free_axis, double zeta_free);

/* Rotation about z by angle_rad. */
Mat3 rot_z(double angle_rad);

/* Velocity and acceleration of B expressed in B (v_x = 0: nonholonomic). */
struct BodyMotion {
    double v_m_s = 0.0;        /* v_y, forward speed */
    double w_rad_s = 0.0;      /* w_z, yaw rate, counter-clockwise positive */
    double a_m_s2 = 0.0;       /* dv_y/dt */
    double alpha_rad_s2 = 0.0; /* dw_z/dt */
};

/* The direction of travel that fixes the friction signs and the caster angles:
 * (v, w) up to a positive factor. Along a path: (1, kappa). */
struct MotionDirection {
    double v = 1.0;
    double w = 0.0;
};

/* What Z depends on (a function of the direction only). */
struct Context {
    double wheel_sign[WMR_WHEELS] = {0.0, 0.0}; /* sgn of each driven wheel's rolling speed */
    Vec3 caster_dir[2];                         /* rolling direction u of front, rear caster (unit, in B) */
};

/* The system (3-14) at one instant. */
struct System {
    MatZ Z = MatZ::Zero();
    VecY Y = VecY::Zero();
};

struct Solution {
    VecX X = VecX::Zero();
    System sys;
    double torque_nm[WMR_WHEELS] = {0.0, 0.0};
};

/* X = X_a sddot + X_b sdot^2 + X_c sdot + X_d along a path: every unknown
 * (columns a, b, c, d). */
using PathTables = Eigen::Matrix<double, kUnknowns, 4>;

/* tau_i = a sddot + b sdot^2 + c sdot + d along a path (plan.h). */
struct TorqueCoefficients {
    double a_nm_s2_m[WMR_WHEELS] = {0.0, 0.0};
    double b_nm_s2_m2[WMR_WHEELS] = {0.0, 0.0};
    double c_nm_s_m[WMR_WHEELS] = {0.0, 0.0};
    double d_nm[WMR_WHEELS] = {0.0, 0.0};
};

/* Body motion along a path of curvature kappa and dkappa/ds at (sdot, sddot). */
BodyMotion path_motion(double kappa_1_m, double dkappa_ds_1_m2, double sdot_m_s, double sddot_m_s2);

class Model {
public:
    /* The robot and weights of a validated configuration (wmr_config_validate). */
    Model(const wmr_robot &robot, const wmr_weights &weights);

    const wmr_robot &robot() const { return robot_; }

    /* Friction signs and caster directions for a direction of travel. A zero
     * direction (at rest) falls back to hint, then to straight ahead. */
    Context context(const MotionDirection &dir) const;
    /* The context of a motion: its own (v, w), or hint when at rest. */
    Context context_of(const BodyMotion &m, const MotionDirection &hint) const;

    /* (3-12..3-14): assemble Z X = Y. with_z = false fills Y only (Z zero). */
    System assemble(const Context &ctx, const BodyMotion &m, bool with_z = true) const;

    /* (3-15): X = W^-1 Z^T (Z W^-1 Z^T)^-1 Y. */
    VecX min_norm(const System &sys) const;
    /* P = W^-1 Z^T (Z W^-1 Z^T)^-1, so that X = P Y. */
    MatP min_norm_operator(const MatZ &Z) const;
    /* Weighted squared norm X^T W X. */
    double weighted_norm2(const VecX &X) const;

    /* Direct inverse dynamics of one motion (friction signs from the motion,
     * hint when at rest). */
    Solution solve(const BodyMotion &m, const MotionDirection &hint = MotionDirection{}) const;

    /* The four tables at one path point, for sdot >= 0: of the torques, and of
     * every unknown (path_tables). */
    TorqueCoefficients coefficients(double kappa_1_m, double dkappa_ds_1_m2) const;
    PathTables path_tables(double kappa_1_m, double dkappa_ds_1_m2) const;

    /* Torque of the free axes of the caster joints (axle spin, steering
     * swivel) after propagation: zero by construction of the caster contact
     * (trail and rolling resistance); returned for the tests. */
    double caster_free_axis_residual(const Context &ctx, const VecX &X) const;

    /* Yaw inertia about B of everything that turns with the body [kg m^2]. */
    double yaw_inertia_kgm2() const;

private:
    Wrench wheel_known(int i, const Context &ctx, const BodyMotion &m) const;
    Wrench caster_column(int k, const Context &ctx) const;
    MatZ assemble_z(const Context &ctx) const;
    VecY assemble_y(const Context &ctx, const BodyMotion &m) const;
    void unit_responses();

    wmr_robot robot_;
    wmr_weights weights_;
    double floor_z_m_;           /* floor in B: -l_bh */
    double load_z_m_;            /* load centre in B */
    Vec3 wheel_pos_[WMR_WHEELS]; /* wheel centres W_i in B */
    Vec3 steer_pos_[2];          /* caster steering joints S_k in B */
    /* made once (constructor): */
    Mat3 r_w_b_;                    /* axes of B in W_i */
    Mat6 spin_free_;                /* C of the axle joints (3-9): free spin axis */
    Mat6 load_to_b_;                /* L of the load centre */
    Mat6 wheel_to_b_[WMR_WHEELS];   /* L of A_i (3-11) */
    Mat6 contact_to_w_[WMR_WHEELS]; /* L of C_i -> W_i */
    Mat6 contact_to_b_[WMR_WHEELS]; /* C_i -> W_i, (3-9), A_i -> B */
    Wrench caster_at_h_;            /* a caster's normal force per newton at H_k, free spin axis */
    VecX w_inv_;                    /* W^-1 of (3-15) */
    enum { kUnitA, kUnitAlpha, kUnitV, kUnitW, kUnitVW, kUnitWW, kUnitTerms };
    VecY y_unit_[kUnitTerms]; /* Y's response to each motion term (unit_responses) */
};

} // namespace planner
} // namespace wmr

#endif /* WMR_PLANNER_MODEL_HPP */
