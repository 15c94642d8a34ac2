/* Plant simulator (sim/include/wmr/plant.hpp): physics sanity against hand
 * formulas, the torque clamp, sensors and determinism. */
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "wmr/config.h"
#include "wmr/plant.hpp"
#include "wmr_test_seed.h"

using wmr::sim::Plant;
using wmr::sim::PlantOptions;

namespace {

constexpr double kPi = 3.14159265358979323846;

wmr_params defaults()
{
    wmr_params p;
    wmr_config_defaults(&p);
    return p;
}

wmr_params load(const char *file)
{
    wmr_params p;
    char err[WMR_ERR_LEN];
    const std::string path = std::string(WMR_CONFIG_DIR) + "/" + file;
    EXPECT_EQ(wmr_config_load(path.c_str(), &p, err, sizeof err), 0) << err;
    return p;
}

double total_mass(const wmr_robot &r)
{
    return r.body_mass_kg + r.load_mass_kg + 2.0 * r.wheel_mass_kg;
}

/* hand formulas, written from the free-body diagram, not from the plant */
double m_eff(const wmr_robot &r)
{
    return total_mass(r) + 2.0 * r.wheel_spin_kgm2 / (r.wheel_radius_m * r.wheel_radius_m);
}
double i_eff(const wmr_robot &r)
{
    const double la = r.half_width_m, R = r.wheel_radius_m;
    return r.body_izz_kgm2 + r.load_izz_kgm2 + 2.0 * (r.wheel_diam_kgm2 + r.wheel_mass_kg * la * la) +
           2.0 * r.wheel_spin_kgm2 * la * la / (R * R);
}

/* Steady swivel of a caster whose axis is at (sx, sy) in B while the body
 * turns counter-clockwise about (cx, cy) in B: the trailing contact
 * c = S - l_g u moves along u, so u is perpendicular to c - C, i.e.
 * u . (S - C) = l_g: the tangent at S turned by asin(l_g / |S - C|) outward. */
double steady_swivel(double cx, double cy, double sx, double sy, double lg)
{
    const double dx = sx - cx, dy = sy - cy, d = std::hypot(dx, dy);
    const double tx = -dy / d, ty = dx / d; /* z x d / |d| */
    const double e = std::asin(lg / d);
    const double ux = std::cos(e) * tx + std::sin(e) * dx / d;
    const double uy = std::cos(e) * ty + std::sin(e) * dy / d;
    return std::atan2(-ux, uy); /* u = (-sin, cos) of the swivel */
}

void run(Plant *p, double tau0, double tau1, double t_s, double dt_s = 1e-3)
{
    const double tau[2] = {tau0, tau1};
    const long n = std::lround(t_s / dt_s);
    for (long k = 0; k < n; ++k) {
        p->apply_torque(tau);
        p->advance(dt_s);
    }
}

} /* namespace */

TEST(Plant, CoastingWithoutFrictionKeepsEnergyAndFollowsTheCircle)
{
    const wmr_params prm = defaults();
    PlantOptions o;
    o.friction = false;
    o.initial_speed_m_s = 0.6;
    o.initial_yaw_rate_rad_s = 0.3;
    Plant p(prm, o);
    const double e0 = p.kinetic_energy_j();
    ASSERT_GT(e0, 1.0);
    double worst = 0.0;
    for (int k = 0; k < 10000; ++k) { /* 10 s */
        run(&p, 0.0, 0.0, 1e-3);
        worst = std::fmax(worst, std::fabs(p.kinetic_energy_j() - e0) / e0);
    }
    EXPECT_LT(worst, 1e-6);
    /* a circle of radius v / w about the centre to the left of the start */
    const double rad = 0.6 / 0.3, th = 0.3 * 10.0;
    const wmr::sim::Pose q = p.pose();
    EXPECT_NEAR(q.theta_rad, th, 1e-9);
    EXPECT_NEAR(q.x_m, -rad * (1.0 - std::cos(th)), 1e-8);
    EXPECT_NEAR(q.y_m, rad * std::sin(th), 1e-8);
    /* casters trail their axes: after a long steady turn each rolls along the
     * tangent of its own circle about the turning centre (-v/w, 0) in B */
    const double lc = prm.robot.caster_y_offset_m, lg = prm.robot.caster_trail_m;
    EXPECT_NEAR(p.caster_swivel_rad(0), steady_swivel(-rad, 0.0, 0.0, lc, lg), 1e-9);
    EXPECT_NEAR(p.caster_swivel_rad(1), steady_swivel(-rad, 0.0, 0.0, -lc, lg), 1e-9);
    EXPECT_NEAR(p.caster_swivel_rad(0), std::atan2(lc, rad), 0.02); /* about the tangent */
}

TEST(Plant, MomentumAndSpinSanity)
{
    const wmr_params prm = defaults();
    PlantOptions o;
    o.friction = false;
    {
        /* equal torques: straight line, no spin generated */
        Plant p(prm, o);
        run(&p, 5.0, 5.0, 2.0);
        EXPECT_NEAR(p.yaw_rate_rad_s(), 0.0, 1e-12);
        EXPECT_NEAR(p.pose().x_m, 0.0, 1e-12);
        EXPECT_NEAR(p.pose().theta_rad, 0.0, 1e-12);
        EXPECT_GT(p.pose().y_m, 0.1);
        /* torque impulse = momentum: m_eff v = 2 beta tau t / R */
        const wmr_robot &r = prm.robot;
        EXPECT_NEAR(p.speed_m_s(), 2.0 * r.gear_ratio * 5.0 * 2.0 / r.wheel_radius_m / m_eff(r), 1e-9);
    }
    {
        /* equal and opposite: spin, no linear momentum */
        Plant p(prm, o);
        run(&p, 4.0, -4.0, 1.0);
        EXPECT_NEAR(p.speed_m_s(), 0.0, 1e-12);
        EXPECT_NEAR(p.pose().x_m, 0.0, 1e-12);
        EXPECT_NEAR(p.pose().y_m, 0.0, 1e-12);
        const wmr_robot &r = prm.robot;
        const double h = 2.0 * r.gear_ratio * 4.0 * r.half_width_m / r.wheel_radius_m * 1.0;
        EXPECT_NEAR(p.yaw_rate_rad_s() * i_eff(r), h, 1e-9 * h);
        /* torques off: the spin is kept */
        const double w = p.yaw_rate_rad_s();
        run(&p, 0.0, 0.0, 1.0);
        EXPECT_NEAR(p.yaw_rate_rad_s(), w, 1e-12);
    }
}

TEST(Plant, PowerBalanceWithoutFriction)
{
    /* d(KE)/dt = sum of beta tau_i phidot_i: the constraint forces do no work */
    const wmr_params prm = defaults();
    PlantOptions o;
    o.friction = false;
    o.substeps = 8;
    Plant p(prm, o);
    double work_j = 0.0;
    const double dt = 1e-3;
    for (int k = 0; k < 3000; ++k) {
        const double t = k * dt;
        const double tau[2] = {6.0 * std::sin(2.0 * t) + 2.0, 3.0 * std::cos(3.0 * t)};
        const double w0 = p.wheel_speed_true_rad_s(0), w1 = p.wheel_speed_true_rad_s(1);
        p.apply_torque(tau);
        p.advance(dt);
        /* trapezoid of the power over the step (torque held) */
        const double b = prm.robot.gear_ratio;
        work_j +=
            0.5 * dt * b * (tau[0] * (w0 + p.wheel_speed_true_rad_s(0)) + tau[1] * (w1 + p.wheel_speed_true_rad_s(1)));
    }
    const double ke = p.kinetic_energy_j();
    ASSERT_GT(ke, 1.0);
    EXPECT_NEAR(ke, work_j, 1e-5 * ke);
}

TEST(Plant, StraightLineAccelerationMatchesHandFormula)
{
    for (const char *file : {"default.ini", "load20.ini"}) {
        SCOPED_TRACE(file);
        const wmr_params prm = load(file);
        const wmr_robot &r = prm.robot;
        Plant p(prm, PlantOptions{});
        const double tau = 4.0;
        run(&p, tau, tau, 1.0);
        const double v0 = p.speed_m_s();
        ASSERT_GT(v0, 0.05);
        /* measure the acceleration over a short interval, compare with
         * m_eff a = 2 beta tau / R - xi_v v - 2 beta xi_c / R - xi_r m g
         * (Coulomb and rolling saturated at this speed) */
        const double dt = 0.01;
        run(&p, tau, tau, dt);
        const double v1 = p.speed_m_s();
        const double vm = 0.5 * (v0 + v1);
        const double force = 2.0 * r.gear_ratio * tau / r.wheel_radius_m - r.viscous_kg_s * vm -
                             2.0 * r.gear_ratio * r.coulomb_nm / r.wheel_radius_m -
                             r.rolling_coeff * total_mass(r) * r.gravity_m_s2;
        EXPECT_NEAR((v1 - v0) / dt, force / m_eff(r), 1e-4 * force / m_eff(r));
        /* terminal speed where drive force = drag */
        Plant q(prm, PlantOptions{});
        run(&q, tau, tau, 60.0);
        const double v_term = (2.0 * r.gear_ratio * (tau - r.coulomb_nm) / r.wheel_radius_m -
                               r.rolling_coeff * total_mass(r) * r.gravity_m_s2) /
                              r.viscous_kg_s;
        EXPECT_NEAR(q.speed_m_s(), v_term, 1e-3 * v_term);
        EXPECT_NEAR(q.pose().x_m, 0.0, 1e-9);
    }
}

TEST(Plant, TurnOnTheSpot)
{
    const wmr_params prm = defaults();
    const wmr_robot &r = prm.robot;
    PlantOptions o;
    o.friction = false;
    Plant p(prm, o);
    const double tau = 3.0, t = 2.0;
    run(&p, tau, -tau, t);
    const double alpha = 2.0 * r.gear_ratio * tau * r.half_width_m / r.wheel_radius_m / i_eff(r);
    EXPECT_NEAR(p.yaw_rate_rad_s(), alpha * t, 1e-9 * alpha * t);
    EXPECT_NEAR(p.pose().theta_rad, 0.5 * alpha * t * t, 1e-7);
    EXPECT_NEAR(p.pose().x_m, 0.0, 1e-12);
    EXPECT_NEAR(p.pose().y_m, 0.0, 1e-12);
    /* the wheels turn in opposite senses, right one forward (CCW turn) */
    EXPECT_NEAR(p.wheel_speed_true_rad_s(0), -p.wheel_speed_true_rad_s(1), 1e-12);
    EXPECT_GT(p.wheel_speed_true_rad_s(0), 0.0);
    /* casters swivel to the tangent: front rolls to the left (+90 deg), rear
     * to the right (-90 deg) */
    const double lc = r.caster_y_offset_m, lg = r.caster_trail_m;
    EXPECT_NEAR(p.caster_swivel_rad(0), steady_swivel(0.0, 0.0, 0.0, lc, lg), 5e-3);
    EXPECT_NEAR(p.caster_swivel_rad(1), steady_swivel(0.0, 0.0, 0.0, -lc, lg), 5e-3);
    EXPECT_NEAR(p.caster_swivel_rad(0), kPi / 2.0, 0.03);
    /* with friction the spin decays once the torque is off */
    Plant f(prm, PlantOptions{});
    run(&f, tau, -tau, t);
    const double w = f.yaw_rate_rad_s();
    run(&f, 0.0, 0.0, 0.5);
    EXPECT_LT(f.yaw_rate_rad_s(), w);
    EXPECT_GT(f.yaw_rate_rad_s(), 0.0);
}

TEST(Plant, FrictionDissipates)
{
    const wmr_params prm = defaults();
    PlantOptions o;
    o.initial_speed_m_s = 0.6;
    o.initial_yaw_rate_rad_s = 0.2;
    Plant p(prm, o);
    double e = p.kinetic_energy_j();
    for (int k = 0; k < 200; ++k) {
        run(&p, 0.0, 0.0, 0.01);
        const double e1 = p.kinetic_energy_j();
        ASSERT_LE(e1, e) << "energy rose at step " << k;
        e = e1;
    }
    EXPECT_LT(e, 0.9 * 0.5 * 124.0 * 0.36);
}

TEST(Plant, TorqueClamp)
{
    const wmr_params prm = defaults();
    Plant p(prm, PlantOptions{});
    const double over[2] = {100.0, -31.0};
    p.apply_torque(over);
    EXPECT_DOUBLE_EQ(p.applied_torque_nm(0), prm.robot.tau_max_nm);
    EXPECT_DOUBLE_EQ(p.applied_torque_nm(1), prm.robot.tau_min_nm);
    EXPECT_TRUE(p.clamped(0));
    EXPECT_TRUE(p.clamped(1));
    EXPECT_EQ(p.clamp_count(), 2u);
    const double ok[2] = {29.5, -30.0};
    p.apply_torque(ok);
    EXPECT_DOUBLE_EQ(p.applied_torque_nm(0), 29.5);
    EXPECT_DOUBLE_EQ(p.applied_torque_nm(1), -30.0);
    EXPECT_FALSE(p.clamped(0));
    EXPECT_FALSE(p.clamped(1));
    EXPECT_EQ(p.clamp_count(), 2u);
    const double bad[2] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()};
    p.apply_torque(bad);
    EXPECT_DOUBLE_EQ(p.applied_torque_nm(0), 0.0);
    EXPECT_DOUBLE_EQ(p.applied_torque_nm(1), 0.0);
    EXPECT_EQ(p.clamp_count(), 4u);
    /* a demand of 1000 N m accelerates exactly like 30 N m */
    PlantOptions o;
    Plant a(prm, o), b(prm, o);
    run(&a, 1000.0, 1000.0, 0.5);
    run(&b, 30.0, 30.0, 0.5);
    EXPECT_EQ(a.speed_m_s(), b.speed_m_s());
}

TEST(Plant, EncoderQuantisationAndWrap)
{
    wmr_params prm = defaults();
    PlantOptions o;
    o.friction = false;
    o.initial_speed_m_s = 1.0;
    Plant p(prm, o);
    EXPECT_EQ(p.encoder_counts(0), 0);
    run(&p, 0.0, 0.0, 0.1);
    const double cpr = prm.drive.encoder_counts_per_rev;
    const double motor_rev = prm.robot.gear_ratio * p.wheel_angle_rad(0) / (2.0 * kPi);
    EXPECT_EQ(p.encoder_counts(0), static_cast<int32_t>(std::floor(motor_rev * cpr)));
    EXPECT_EQ(p.encoder_counts(1), p.encoder_counts(0));
    EXPECT_NEAR(p.wheel_velocity_rad_s(0), 1.0 / prm.robot.wheel_radius_m, 1e-12);
    EXPECT_EQ(p.motor_velocity_counts_s(0), static_cast<int32_t>(std::nearbyint(
                                                prm.robot.gear_ratio * cpr / (2.0 * kPi * prm.robot.wheel_radius_m))));
    /* backwards: counts go negative (floor) */
    PlantOptions ob = o;
    ob.initial_speed_m_s = -1.0;
    Plant n(prm, ob);
    run(&n, 0.0, 0.0, 0.1);
    EXPECT_LT(n.encoder_counts(0), 0);
    /* int32 wrap: with a huge count resolution the counter passes 2^31 */
    prm.drive.encoder_counts_per_rev = 1 << 30;
    Plant w(prm, o);
    int32_t prev = w.encoder_counts(0);
    bool wrapped = false;
    for (int k = 0; k < 1000; ++k) { /* 3.8e9 counts in 1 s */
        run(&w, 0.0, 0.0, 0.001);
        const int32_t c = w.encoder_counts(0);
        /* wrap-safe delta, as the firmware takes it */
        const int32_t d = static_cast<int32_t>(static_cast<uint32_t>(c) - static_cast<uint32_t>(prev));
        EXPECT_GT(d, 0);
        wrapped = wrapped || c < prev;
        prev = c;
    }
    EXPECT_TRUE(wrapped);
}

TEST(Plant, SameSeedSameOutputBitForBit)
{
    const uint64_t seed = wmr_test_seed(20031208u);
    const wmr_params prm = load("load20.ini");
    PlantOptions o;
    o.seed = seed;
    o.encoder_noise_counts = 2.0;
    o.velocity_noise_rad_s = 0.01;
    o.uncertainty_percent = 5.0;
    o.random_uncertainty_signs = true;
    auto trace = [&](const PlantOptions &opt) {
        Plant p(prm, opt);
        std::vector<double> out;
        for (int k = 0; k < 2000; ++k) {
            const double t = 1e-3 * k;
            const double tau[2] = {10.0 * std::sin(t), 8.0 * std::cos(1.3 * t)};
            p.apply_torque(tau);
            p.advance(1e-3);
            out.push_back(static_cast<double>(p.encoder_counts(0)));
            out.push_back(static_cast<double>(p.encoder_counts(1)));
            out.push_back(p.wheel_velocity_rad_s(0));
            out.push_back(p.wheel_velocity_rad_s(1));
            out.push_back(p.pose().x_m);
            out.push_back(p.pose().y_m);
            out.push_back(p.pose().theta_rad);
        }
        return out;
    };
    const std::vector<double> a = trace(o), b = trace(o);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
    PlantOptions o2 = o;
    o2.seed = seed + 1u;
    const std::vector<double> c = trace(o2);
    EXPECT_NE(std::memcmp(a.data(), c.data(), a.size() * sizeof(double)), 0);
}

TEST(Plant, NoiseHasTheRequestedSpread)
{
    const uint64_t seed = wmr_test_seed(7u);
    const wmr_params prm = defaults();
    PlantOptions o;
    o.seed = seed;
    o.velocity_noise_rad_s = 0.02;
    Plant p(prm, o);
    double sum = 0.0, sum2 = 0.0;
    const int n = 20000;
    for (int k = 0; k < n; ++k) {
        p.advance(1e-3);
        const double e = p.wheel_velocity_rad_s(0) - p.wheel_speed_true_rad_s(0);
        sum += e;
        sum2 += e * e;
    }
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    EXPECT_NEAR(mean, 0.0, 5.0 * 0.02 / std::sqrt(n));
    EXPECT_NEAR(sd, 0.02, 0.02 * 0.05);
}

TEST(Plant, UncertaintyScalesTheTruePlant)
{
    const wmr_params prm = defaults();
    PlantOptions o;
    o.uncertainty_percent = 5.0;
    Plant p(prm, o);
    EXPECT_DOUBLE_EQ(p.true_robot().body_mass_kg, prm.robot.body_mass_kg * 1.05);
    EXPECT_DOUBLE_EQ(p.true_robot().body_izz_kgm2, prm.robot.body_izz_kgm2 * 1.05);
    EXPECT_DOUBLE_EQ(p.true_robot().viscous_kg_s, prm.robot.viscous_kg_s * 1.05);
    EXPECT_DOUBLE_EQ(p.true_robot().half_width_m, prm.robot.half_width_m); /* geometry is not uncertain */
    /* a heavier plant accelerates less under the same torque */
    Plant nominal(prm, PlantOptions{});
    run(&p, 5.0, 5.0, 1.0);
    run(&nominal, 5.0, 5.0, 1.0);
    EXPECT_LT(p.speed_m_s(), nominal.speed_m_s());
    o.random_uncertainty_signs = true;
    o.seed = wmr_test_seed(3u);
    Plant q(prm, o);
    const double f = q.true_robot().body_mass_kg / prm.robot.body_mass_kg;
    EXPECT_TRUE(std::fabs(f - 1.05) < 1e-12 || std::fabs(f - 0.95) < 1e-12) << f;
}

TEST(Plant, IntegratorConverges)
{
    /* RK4: halving the substep shrinks the error ~16x; 4 substeps per 1 ms are
     * well inside 1 um on a 3 s manoeuvre with casters */
    const wmr_params prm = defaults();
    auto final_pose = [&](int substeps) {
        PlantOptions o;
        o.substeps = substeps;
        o.initial_swivel_rad = {{1.0, -2.0}};
        Plant p(prm, o);
        for (int k = 0; k < 3000; ++k) {
            const double t = 1e-3 * k;
            const double tau[2] = {6.0 + 4.0 * std::sin(3.0 * t), 2.0 - 5.0 * std::cos(2.0 * t)};
            p.apply_torque(tau);
            p.advance(1e-3);
        }
        return p.pose();
    };
    const wmr::sim::Pose ref = final_pose(64), p1 = final_pose(1), p2 = final_pose(2), p4 = final_pose(4);
    std::printf("RK4 position error after 3 s: 1 substep %.3g m, 2: %.3g m, 4: %.3g m\n",
                std::hypot(p1.x_m - ref.x_m, p1.y_m - ref.y_m), std::hypot(p2.x_m - ref.x_m, p2.y_m - ref.y_m),
                std::hypot(p4.x_m - ref.x_m, p4.y_m - ref.y_m));
    const double e1 = std::hypot(p1.x_m - ref.x_m, p1.y_m - ref.y_m);
    const double e4 = std::hypot(p4.x_m - ref.x_m, p4.y_m - ref.y_m);
    EXPECT_LT(e4, 1e-6);
    EXPECT_LT(e4, e1);
}

TEST(Plant, BadInputIsRejectedWithFieldAndValue)
{
    wmr_params prm = defaults();
    PlantOptions o;
    o.substeps = 0;
    std::string err;
    EXPECT_EQ(Plant::validate(prm, o, &err), -EINVAL);
    EXPECT_NE(err.find("options.substeps"), std::string::npos) << err;
    EXPECT_NE(err.find("0"), std::string::npos) << err;
    EXPECT_THROW(Plant(prm, o), std::invalid_argument);
    o = PlantOptions{};
    prm.robot.wheel_radius_m = -0.18;
    EXPECT_EQ(Plant::validate(prm, o, &err), -EINVAL);
    EXPECT_NE(err.find("robot.wheel_radius_m"), std::string::npos) << err;
    EXPECT_NE(err.find("-0.18"), std::string::npos) << err;
    prm = defaults();
    o.velocity_noise_rad_s = std::nan("");
    EXPECT_EQ(Plant::validate(prm, o, &err), -EINVAL);
    EXPECT_NE(err.find("velocity_noise_rad_s"), std::string::npos) << err;
    /* a bad dt changes nothing */
    Plant p(defaults(), PlantOptions{});
    const double tau[2] = {10.0, 10.0};
    p.apply_torque(tau);
    p.advance(-1.0);
    p.advance(std::nan(""));
    EXPECT_EQ(p.time_s(), 0.0);
    EXPECT_EQ(p.speed_m_s(), 0.0);
}

TEST(Plant, SourcesIncludeNoFirmwareModelCode)
{
    /* the plant shares parameters, never equations, with the controller */
    for (const char *rel : {"/sim/src/plant.cpp", "/sim/src/slip.cpp", "/sim/src/contact.cpp",
                            "/sim/include/wmr/plant.hpp", "/sim/include/wmr/contact.hpp"}) {
        const std::string path = std::string(WMR_SOURCE_DIR) + rel;
        std::ifstream f(path);
        ASSERT_TRUE(f.good()) << path;
        std::string line;
        int includes = 0;
        while (std::getline(f, line)) {
            if (line.rfind("#include", 0) != 0) {
                continue;
            }
            ++includes;
            if (line.find("\"wmr/") != std::string::npos) {
                EXPECT_TRUE(line.find("\"wmr/params.h\"") != std::string::npos ||
                            line.find("\"wmr/plant.hpp\"") != std::string::npos ||
                            line.find("\"wmr/contact.hpp\"") != std::string::npos)
                    << path << ": " << line;
            }
        }
        EXPECT_GT(includes, 0) << path;
    }
}

TEST(Plant, NormalForcesAndWheelLift)
{
    const wmr_params prm = defaults();
    const wmr_robot &r = prm.robot;
    const double w4 = 0.25 * total_mass(r) * r.gravity_m_s2;
    Plant rest(prm, PlantOptions{});
    for (double n : rest.normal_forces_n()) {
        EXPECT_NEAR(n, w4, 1e-9);
    }
    EXPECT_NEAR(rest.min_normal_force_raw_n(), w4, 1e-9);
    /* a left turn loads the outer (right) wheel: N_0 - N_1 = (sum m h v w + I_s (phidot_0 + phidot_1) w) / l_a */
    PlantOptions o;
    o.friction = false;
    o.initial_speed_m_s = 1.0;
    o.initial_yaw_rate_rad_s = 0.5;
    Plant turn(prm, o);
    turn.advance(1e-3);
    const double mh = r.body_mass_kg * r.com_height_m + 2.0 * r.wheel_mass_kg * r.wheel_radius_m;
    const double dn = (mh * 1.0 * 0.5 + r.wheel_spin_kgm2 * (2.0 * 1.0 / r.wheel_radius_m) * 0.5) / r.half_width_m;
    const std::array<double, 4> n = turn.normal_forces_n();
    EXPECT_NEAR(n[0] - n[1], dn, 1e-9 * dn);
    EXPECT_NEAR(n[0] + n[1] + n[2] + n[3], 4.0 * w4, 1e-9 * w4);
    EXPECT_GT(turn.min_normal_force_raw_n(), 0.0);
    /* 3 m/s at 3 rad/s: the inner wheel would lift */
    o.initial_speed_m_s = 3.0;
    o.initial_yaw_rate_rad_s = 3.0;
    Plant fast(prm, o);
    fast.advance(1e-3);
    EXPECT_LT(fast.min_normal_force_raw_n(), 0.0);
    EXPECT_EQ(fast.normal_forces_n()[1], 0.0); /* clipped: a wheel does not pull on the floor */
}

/* ---- the slipping plant (PlantOptions::contact = kSlipping, docs/sim.md "Slip") ---- */

namespace {

PlantOptions slipping(double mu, int substeps = 2)
{
    PlantOptions o;
    o.contact = wmr::sim::Contact::kSlipping;
    o.floor_friction = mu;
    o.substeps = substeps;
    return o;
}

/* accelerate, turn, brake, coast: torques well inside the grip of mu = 0.8 */
void drive_pattern(Plant *p, double scale)
{
    run(p, 8.0 * scale, 8.0 * scale, 1.0);
    run(p, 4.0 * scale, -1.0 * scale, 1.5);
    run(p, -8.0 * scale, -8.0 * scale, 0.5);
    run(p, 0.0, 0.0, 1.0);
}

} /* namespace */

TEST(PlantSlip, WithGripItFollowsTheRollingPlant)
{
    const wmr_params prm = defaults();
    Plant roll(prm, PlantOptions{});
    Plant slip(prm, slipping(0.8));
    drive_pattern(&roll, 0.6);
    drive_pattern(&slip, 0.6);
    const auto &st = slip.contact_stats();
    std::printf("rolling (%.5f, %.5f, %.5f), slipping (%.5f, %.5f, %.5f); friction used %.4f / %.4f\n", roll.pose().x_m,
                roll.pose().y_m, roll.pose().theta_rad, slip.pose().x_m, slip.pose().y_m, slip.pose().theta_rad,
                st.peak_friction_used[0], st.peak_friction_used[1]);
    EXPECT_LT(st.slip_distance_m[0] + st.slip_distance_m[1], 1e-9);
    EXPECT_GT(st.peak_friction_used[0], 0.3); /* the pattern asks the floor for something */
    EXPECT_LT(st.peak_friction_used[0], 0.8);
    EXPECT_NEAR(slip.pose().x_m, roll.pose().x_m, 2e-3);
    EXPECT_NEAR(slip.pose().y_m, roll.pose().y_m, 2e-3);
    EXPECT_NEAR(slip.pose().theta_rad, roll.pose().theta_rad, 2e-3);
    EXPECT_NEAR(slip.lateral_speed_m_s(), 0.0, 1e-6); /* what the friction solve leaves */
    for (unsigned i = 0; i < 2u; ++i) {
        EXPECT_NEAR(slip.wheel_speed_true_rad_s(i), roll.wheel_speed_true_rad_s(i), 2e-3);
    }
}

TEST(PlantSlip, EnergyBalancesWithEveryFrictionsWork)
{
    const wmr_params prm = defaults();
    for (double mu : {0.8, 0.3}) {
        Plant p(prm, slipping(mu));
        drive_pattern(&p, 2.0); /* slips on 0.3 and on 0.8 */
        const auto &st = p.contact_stats();
        const double residual = p.kinetic_energy_j() - (st.drive_work_j - st.dissipated_j);
        std::printf("mu %.1f: drive %.3f J, dissipated %.3f J (slip %.3f J), kinetic %.6f J, residual %.3g J\n", mu,
                    st.drive_work_j, st.dissipated_j, st.slip_dissipated_j, p.kinetic_energy_j(), residual);
        EXPECT_GT(st.slip_dissipated_j, 1.0);
        EXPECT_LE(st.slip_dissipated_j, st.dissipated_j);
        EXPECT_NEAR(residual, 0.0, 1e-9 * st.drive_work_j);
    }
}

TEST(PlantSlip, SpinningWheelsPushWithTheFloorsFrictionAndConverge)
{
    /* 30 N m at each motor on mu = 0.3 from rest: the wheels spin, each pushes
     * with mu N; the casters take half the weight and do not push */
    const wmr_params prm = defaults();
    const double m = total_mass(prm.robot), g = prm.robot.gravity_m_s2, mu = 0.3;
    double dist[3] = {0.0, 0.0, 0.0};
    int k = 0;
    for (int sub : {1, 2, 8}) {
        Plant p(prm, slipping(mu, sub));
        run(&p, 30.0, 30.0, 0.5);
        const double v = p.speed_m_s();
        /* rolling resistance and viscous drag take a little */
        const double a_hand = mu * 0.5 * m * g / m - prm.robot.viscous_kg_s * 0.5 * v / m;
        EXPECT_NEAR(v / 0.5, a_hand, 0.02 * a_hand) << "substeps " << sub;
        EXPECT_GT(p.slip_speed_m_s(0), 1.0);
        EXPECT_NEAR(p.friction_used(0), mu, 1e-9);
        dist[k++] = p.contact_stats().slip_distance_m[0];
    }
    std::printf("slip distance at 1, 2, 8 substeps: %.6f, %.6f, %.6f m\n", dist[0], dist[1], dist[2]);
    EXPECT_NEAR(dist[1], dist[2], 0.01 * dist[2]);
}

TEST(PlantSlip, AHardTurnLiftsAWheelAndAHarderOneTipsTheRobot)
{
    const wmr_params prm = defaults();
    PlantOptions o = slipping(2.0);
    o.initial_speed_m_s = 3.0;
    Plant lift(prm, o);
    const auto &sl = lift.contact_stats();
    for (int k = 0; k < 1000 && sl.lift_events[1] == 0u; ++k) {
        run(&lift, 30.0, -30.0, 1e-3); /* turning left at speed: the inner (left) wheel unloads */
    }
    std::printf("mu 2.0: lifts %u %u %u %u at %.3f s, least raw normal %.1f N, tipped %d\n", sl.lift_events[0],
                sl.lift_events[1], sl.lift_events[2], sl.lift_events[3], lift.time_s(), sl.min_normal_force_n,
                lift.tipped());
    ASSERT_EQ(sl.lift_events[1], 1u);
    EXPECT_LT(sl.min_normal_force_n, 0.0);
    EXPECT_FALSE(lift.tipped());
    EXPECT_DOUBLE_EQ(lift.normal_forces_n()[1], 0.0);
    double sum = 0.0;
    for (double n : lift.normal_forces_n()) {
        EXPECT_GE(n, 0.0);
        sum += n;
    }
    EXPECT_NEAR(sum, total_mass(prm.robot) * prm.robot.gravity_m_s2, 1e-9 * sum);

    o = slipping(3.0);
    o.initial_speed_m_s = 3.0;
    Plant tip(prm, o);
    run(&tip, 30.0, -30.0, 2.0);
    EXPECT_TRUE(tip.tipped());
    const double t_tip = tip.contact_stats().tip_time_s;
    std::printf("mu 3.0: tipped at %.3f s\n", t_tip);
    EXPECT_GT(t_tip, 0.0);
    const wmr::sim::Pose at_tip = tip.pose();
    run(&tip, 30.0, -30.0, 0.5);
    EXPECT_DOUBLE_EQ(tip.pose().x_m, at_tip.x_m); /* on its side it stays */
    EXPECT_DOUBLE_EQ(tip.speed_m_s(), 0.0);
}

TEST(PlantSlip, TheDrivesFollowTheMotorsTorqueSpeedLine)
{
    wmr_params prm = defaults();
    prm.robot.motor_stall_torque_nm = 5.0;
    prm.robot.motor_no_load_speed_rad_s = 60.0;
    Plant p(prm, slipping(0.8));
    run(&p, 30.0, 30.0, 4.0);
    const double motor = prm.robot.gear_ratio * p.wheel_speed_true_rad_s(0);
    const double line = 5.0 * (1.0 - motor / 60.0);
    std::printf("motor %.3f rad/s, applied %.4f N m, line %.4f N m\n", motor, p.applied_torque_nm(0), line);
    EXPECT_NEAR(p.applied_torque_nm(0), line, 1e-12);
    EXPECT_LT(motor, 60.0);
    EXPECT_TRUE(p.clamped(0));
}
