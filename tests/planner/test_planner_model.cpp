// The inverse dynamics of tools/planner (docs/model.md): the weighted
// minimum-norm solution, hand-checkable physics, and the structure of Z.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "wmr/config.h"
#include "wmr/planner/model.hpp"
#include "wmr_test_seed.h"

namespace {

using namespace wmr::planner;

wmr_params defaults()
{
    wmr_params p;
    wmr_config_defaults(&p);
    return p;
}

BodyMotion random_motion(std::mt19937_64 &rng)
{
    std::uniform_real_distribution<double> v(-3.0, 3.0), w(-3.0, 3.0), a(-6.0, 6.0), al(-8.0, 8.0);
    BodyMotion m;
    m.v_m_s = v(rng);
    m.w_rad_s = w(rng);
    m.a_m_s2 = a(rng);
    m.alpha_rad_s2 = al(rng);
    return m;
}

TEST(PlannerModel, MinNormSolvesZXeqYAndNullSpaceStepsIncreaseTheWeightedNorm)
{
    std::mt19937_64 rng(wmr_test_seed(20260213));
    std::normal_distribution<double> gauss(0.0, 1.0);
    const double weights[][2] = {{1.0, 1.0}, {10.0, 0.5}, {0.01, 3.0}};
    for (const auto &wt : weights) {
        wmr_params p = defaults();
        p.robot.load_mass_kg = 20.0;
        p.robot.load_izz_kgm2 = 2.1333333333333333;
        p.weights.actuator = wt[0];
        p.weights.contact = wt[1];
        const Model model(p.robot, p.weights);
        for (int trial = 0; trial < 200; ++trial) {
            const BodyMotion m = random_motion(rng);
            const Solution sol = model.solve(m);
            const VecY r = sol.sys.Z * sol.X - sol.sys.Y;
            EXPECT_LE(r.norm(), 1e-9 * (1.0 + sol.sys.Y.norm())) << "trial " << trial;
            // Z has full row rank 8: a null space of dimension 2 (the lateral
            // split between the driven wheels, the four-point support)
            Eigen::FullPivLU<MatZ> lu(sol.sys.Z);
            ASSERT_EQ(lu.rank(), kEquations);
            const Eigen::MatrixXd null = lu.kernel();
            ASSERT_EQ(null.cols(), kUnknowns - kEquations);
            const double n0 = model.weighted_norm2(sol.X);
            for (int step = 0; step < 10; ++step) {
                Eigen::VectorXd c(null.cols());
                for (Eigen::Index j = 0; j < c.size(); ++j) {
                    c(j) = gauss(rng);
                }
                VecX dx = null * c;
                dx *= (1e-3 + std::fabs(gauss(rng))) * (1.0 + sol.X.norm()) / dx.norm();
                const VecX x1 = sol.X + dx;
                EXPECT_LE((sol.sys.Z * x1 - sol.sys.Y).norm(), 1e-8 * (1.0 + sol.sys.Y.norm()));
                EXPECT_GT(model.weighted_norm2(x1), n0) << "trial " << trial << " step " << step;
            }
        }
    }
}

TEST(PlannerModel, CasterFreeAxesCarryNothing)
{
    std::mt19937_64 rng(wmr_test_seed(7));
    const wmr_params p = defaults();
    const Model model(p.robot, p.weights);
    for (int trial = 0; trial < 100; ++trial) {
        const BodyMotion m = random_motion(rng);
        const Solution sol = model.solve(m);
        EXPECT_LE(model.caster_free_axis_residual(model.context_of(m, MotionDirection{}), sol.X), 1e-9);
    }
}

// Straight line, no load. The check is
//   tau_0 + tau_1 = R (m_total a + xi_v v) / beta  within 1 %.
// What else the model puts in that sum, exactly:
//   wheel spin inertia 2 I_s a / (R beta)  (1.25 % of the mass term for Table 1),
//   Coulomb 2 xi_c, rolling resistance xi_r m_total g R / beta (0.0546 N m).
// Spin inertia alone exceeds 1 % of the mass term, so m_total here includes the
// wheels' rotating mass 2 I_s / R^2 besides m_b + m_L + 2 m_w (wmr_total_mass_kg);
// at a = 1 m/s^2, v = 2 m/s the two friction terms are 0.81 % of the sum.
TEST(PlannerModel, StraightLineTorqueSumMatchesHandPhysics)
{
    const wmr_params p = defaults();
    const wmr_robot &r = p.robot;
    const Model model(r, p.weights);
    const double a = 1.0, v = 2.0;
    BodyMotion m;
    m.v_m_s = v;
    m.a_m_s2 = a;
    const Solution sol = model.solve(m);
    const double sum = sol.torque_nm[0] + sol.torque_nm[1];
    const double m_total = wmr_total_mass_kg(&r) + 2.0 * r.wheel_spin_kgm2 / (r.wheel_radius_m * r.wheel_radius_m);
    const double hand = r.wheel_radius_m * (m_total * a + r.viscous_kg_s * v) / r.gear_ratio;
    std::printf("straight line a = %g, v = %g: tau_0 + tau_1 = %.6f N m, hand %.6f N m (%.3f %%)\n", a, v, sum, hand,
                100.0 * (sum - hand) / hand);
    EXPECT_NEAR(sum, hand, 0.01 * hand);
    EXPECT_NEAR(sol.torque_nm[0], sol.torque_nm[1], 1e-12 * std::fabs(sum));

    // and exactly, every term
    const double exact = hand + 2.0 * r.coulomb_nm +
                         r.rolling_coeff * wmr_total_mass_kg(&r) * r.gravity_m_s2 * r.wheel_radius_m / r.gear_ratio;
    EXPECT_NEAR(sum, exact, 1e-9 * exact);

    // braking: the same with a < 0
    m.a_m_s2 = -2.5;
    const Solution brake = model.solve(m);
    const double exact_b = r.wheel_radius_m * (m_total * m.a_m_s2 + r.viscous_kg_s * v) / r.gear_ratio +
                           2.0 * r.coulomb_nm +
                           r.rolling_coeff * wmr_total_mass_kg(&r) * r.gravity_m_s2 * r.wheel_radius_m / r.gear_ratio;
    EXPECT_NEAR(brake.torque_nm[0] + brake.torque_nm[1], exact_b, 1e-9 * std::fabs(exact_b));
}

TEST(PlannerModel, LoadAddsItsMassOnAStraightLine)
{
    wmr_params p = defaults();
    const Model empty(p.robot, p.weights);
    p.robot.load_mass_kg = 20.0;
    p.robot.load_izz_kgm2 = 2.1333333333333333;
    const Model loaded(p.robot, p.weights);
    BodyMotion m;
    m.v_m_s = 1.0;
    m.a_m_s2 = 1.0;
    const double d = loaded.solve(m).torque_nm[0] + loaded.solve(m).torque_nm[1] -
                     (empty.solve(m).torque_nm[0] + empty.solve(m).torque_nm[1]);
    const wmr_robot &r = p.robot;
    // 20 kg of inertia plus its rolling resistance
    const double hand = r.wheel_radius_m * 20.0 * (1.0 + r.rolling_coeff * r.gravity_m_s2) / r.gear_ratio;
    EXPECT_NEAR(d, hand, 1e-9 * hand);
}

// Turn on the spot: equal and opposite torques; with the Coulomb and rolling
// friction off, closed form from the yaw inertia:
//   tau_0 = R (I_yaw alpha + xi_v l_a^2 w) / (2 l_a beta) + I_s (l_a alpha / R) / beta,
//   I_yaw = I_b + I_L + 2 (I_diam + m_w l_a^2).
TEST(PlannerModel, PureRotationGivesEqualAndOppositeTorquesSetByTheYawInertia)
{
    wmr_params p = defaults();
    BodyMotion m;
    m.w_rad_s = 0.7;
    m.alpha_rad_s2 = 1.3;
    {
        const Model model(p.robot, p.weights);
        const Solution sol = model.solve(m);
        EXPECT_NEAR(sol.torque_nm[0], -sol.torque_nm[1], 1e-12 * std::fabs(sol.torque_nm[0]));
    }
    p.robot.coulomb_nm = 0.0;
    p.robot.rolling_coeff = 0.0;
    const wmr_robot &r = p.robot;
    const Model model(r, p.weights);
    const Solution sol = model.solve(m);
    const double la = r.half_width_m, R = r.wheel_radius_m;
    const double i_yaw = r.body_izz_kgm2 + r.load_izz_kgm2 + 2.0 * (r.wheel_diam_kgm2 + r.wheel_mass_kg * la * la);
    EXPECT_NEAR(model.yaw_inertia_kgm2(), i_yaw, 1e-12 * i_yaw);
    const double hand =
        R * (i_yaw * m.alpha_rad_s2 + r.viscous_kg_s * la * la * m.w_rad_s) / (2.0 * la * r.gear_ratio) +
        r.wheel_spin_kgm2 * (la * m.alpha_rad_s2 / R) / r.gear_ratio;
    std::printf("pure rotation w = %g, alpha = %g: tau = %.6f / %.6f N m, hand %.6f N m\n", m.w_rad_s, m.alpha_rad_s2,
                sol.torque_nm[0], sol.torque_nm[1], hand);
    EXPECT_GT(sol.torque_nm[0], 0.0); // a left (counter-clockwise) turn drives the right wheel forward
    EXPECT_NEAR(sol.torque_nm[0], hand, 1e-9 * hand);
    EXPECT_NEAR(sol.torque_nm[1], -hand, 1e-9 * hand);
}

TEST(PlannerModel, StaticWeightIsCarriedByTheFourContacts)
{
    wmr_params p = defaults();
    p.robot.coulomb_nm = 0.0; // at rest the friction signs come from the hint: switch them off
    p.robot.rolling_coeff = 0.0;
    const Model model(p.robot, p.weights);
    const Solution sol = model.solve(BodyMotion{});
    const double weight = wmr_total_mass_kg(&p.robot) * p.robot.gravity_m_s2;
    const double sum = sol.X(kFz0) + sol.X(kFz1) + sol.X(kNormalFront) + sol.X(kNormalRear);
    EXPECT_NEAR(sum, weight, 1e-9 * weight);
    EXPECT_NEAR(sol.X(kFz0), sol.X(kFz1), 1e-9 * weight);
    EXPECT_NEAR(sol.torque_nm[0], 0.0, 1e-12);
    // the caster contacts trail l_g behind their steering axes (hint: forward):
    // front at y = l_c - l_g, rear at -(l_c + l_g); no pitch moment about B
    const double lc = p.robot.caster_y_offset_m, lg = p.robot.caster_trail_m;
    EXPECT_NEAR(sol.X(kNormalFront) * (lc - lg), sol.X(kNormalRear) * (lc + lg), 1e-9 * weight);
    for (int j : {kFz0, kFz1, kNormalFront, kNormalRear}) {
        EXPECT_GT(sol.X(j), 0.2 * weight) << j;
    }
}

// A centripetal acceleration moves normal load to the outer wheel and is
// carried by lateral contact forces (no drive torque beyond friction).
TEST(PlannerModel, SteadyTurnLoadsTheOuterWheel)
{
    const wmr_params p = defaults();
    const Model model(p.robot, p.weights);
    BodyMotion m;
    m.v_m_s = 1.5;
    m.w_rad_s = 1.0; // left turn: the right wheel (0) is outside
    const Solution sol = model.solve(m);
    EXPECT_GT(sol.X(kFz0), sol.X(kFz1));
    const double lateral = sol.X(kFx0) + sol.X(kFx1);
    const double m_total = wmr_total_mass_kg(&p.robot);
    // centripetal force towards the centre (-x) = m v w (casters carry none)
    EXPECT_NEAR(lateral, -m_total * m.v_m_s * m.w_rad_s,
                1e-3 * m_total * m.v_m_s * m.w_rad_s); // caster rolling resistance: tiny x part
}

TEST(PlannerModel, WrenchTransformMovesTorqueByTheLeverArm)
{
    const Mat6 L = wrench_transform(rot_z(0.5 * 3.14159265358979323846), Vec3(1.0, 2.0, 3.0));
    Wrench f;
    f << 1.0, 0.0, 0.0, 0.0, 0.0, 0.0; // x force in A = +y force in B
    const Wrench g = L * f;
    EXPECT_NEAR(g(0), 0.0, 1e-15);
    EXPECT_NEAR(g(1), 1.0, 1e-15);
    // tau = p x f = (1,2,3) x (0,1,0) = (-3, 0, 1)
    EXPECT_NEAR(g(3), -3.0, 1e-15);
    EXPECT_NEAR(g(4), 0.0, 1e-15);
    EXPECT_NEAR(g(5), 1.0, 1e-15);
    const Mat6 C = coupling_matrix(3, 0.25);
    EXPECT_DOUBLE_EQ(C(3, 3), 0.25);
    EXPECT_DOUBLE_EQ(C(0, 0), 1.0);
}

} // namespace

// Cross-check with the firmware's lumped planar model (firmware/include/wmr/
// rigid_model.h, written independently): the same conventions (wheel 0 right,
// left turn positive, motor torques) and the same physics up to what the
// lumped model leaves out (caster rolling-resistance moments, the normal-load
// distribution the rolling resistance sees): 0.02 N m + 0.5 %.
extern "C" {
#include "wmr/rigid_model.h"
}

TEST(PlannerModel, AgreesWithTheFirmwaresLumpedModel)
{
    std::mt19937_64 rng(wmr_test_seed(99));
    std::uniform_real_distribution<double> v(0.05, 3.0), w(-1.5, 1.5), a(-4.0, 4.0), al(-4.0, 4.0);
    wmr_params p = defaults();
    p.robot.load_mass_kg = 20.0;
    p.robot.load_izz_kgm2 = 2.1333333333333333;
    const Model model(p.robot, p.weights);
    wmr_rigid_model rm;
    wmr_rigid_model_init(&p.robot, &rm);
    double worst = 0.0;
    for (int trial = 0; trial < 500; ++trial) {
        BodyMotion m;
        m.v_m_s = v(rng);
        m.w_rad_s = w(rng);
        m.a_m_s2 = a(rng);
        m.alpha_rad_s2 = al(rng);
        const Solution sol = model.solve(m);
        double t[WMR_WHEELS];
        wmr_rigid_inverse(&rm, m.v_m_s, m.w_rad_s, m.a_m_s2, m.alpha_rad_s2, t);
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            const double d = std::fabs(sol.torque_nm[i] - t[i]);
            worst = std::fmax(worst, d);
            EXPECT_LE(d, 0.02 + 0.005 * std::fabs(t[i])) << "trial " << trial << " wheel " << i;
        }
    }
    std::printf("worst difference to wmr_rigid_inverse: %.4f N m\n", worst);
}
