/* A valid plan for the tests: a quarter circle of radius 2 m sampled at ds,
 * a trapezoid-free constant-acceleration time law, and made-up but finite
 * inverse-dynamics tables. Made for the configuration *p. */
#ifndef WMR_TEST_PLAN_FIXTURE_H
#define WMR_TEST_PLAN_FIXTURE_H

#include <cmath>
#include <cstdint>
#include <vector>

extern "C" {
#include "wmr/config.h"
#include "wmr/plan.h"
}

struct test_plan {
    wmr_plan_header header;
    std::vector<wmr_plan_sample> samples;
    std::vector<uint8_t> bytes;
};

inline test_plan make_test_plan(const wmr_params &p, uint32_t n, bool with_optimal = false)
{
    test_plan tp{};
    wmr_plan_header_init(&tp.header);
    wmr_plan_header &h = tp.header;
    const double radius_m = 2.0;
    const double length_m = radius_m * M_PI / 2.0;
    h.flags = with_optimal ? WMR_PLAN_FLAG_HAS_OPTIMAL : 0u;
    h.model_hash = wmr_model_hash(&p.robot, &p.weights);
    h.sample_count = n;
    h.ds_m = length_m / static_cast<double>(n - 1u);
    h.duration_nominal_s = 10.0;
    h.eta_paper = 0.9;
    h.eta_exact = 0.95;
    h.duration_optimal_s = with_optimal ? 7.5 : 0.0;
    h.tau_max_nm = p.robot.tau_max_nm;
    h.tau_min_nm = p.robot.tau_min_nm;
    h.start_pose[0] = 0.0;
    h.start_pose[1] = 0.0;
    h.start_pose[2] = 0.0;
    h.goal_pose[0] = -radius_m;
    h.goal_pose[1] = radius_m;
    h.goal_pose[2] = M_PI / 2.0;
    h.contact_decel_1_s = 0.3;
    const double accel_m_s2 = 2.0 * length_m / (h.duration_nominal_s * h.duration_nominal_s);
    tp.samples.resize(n);
    for (uint32_t k = 0; k < n; ++k) {
        wmr_plan_sample &s = tp.samples[k];
        const double s_m = static_cast<double>(k) * h.ds_m;
        const double th = s_m / radius_m;
        s.s_m = s_m;
        /* left turn about (-R, 0): starts at the origin heading +y of F */
        s.x_m = -radius_m + radius_m * std::cos(th);
        s.y_m = radius_m * std::sin(th);
        s.theta_rad = th;
        s.dx_ds = -std::sin(th);
        s.dy_ds = std::cos(th);
        s.dtheta_ds_1_m = 1.0 / radius_m;
        s.d2x_ds2_1_m = -std::cos(th) / radius_m;
        s.d2y_ds2_1_m = -std::sin(th) / radius_m;
        s.d2theta_ds2_1_m2 = 0.0;
        /* s = a t^2 / 2; t(0) = 0, strictly increasing */
        s.t_nominal_s = std::sqrt(2.0 * s_m / accel_m_s2);
        s.sdot_nominal_m_s = accel_m_s2 * s.t_nominal_s;
        s.sddot_nominal_m_s2 = accel_m_s2;
        s.sdot_opt_m_s = with_optimal ? 0.5 + 0.01 * static_cast<double>(k % 7u) : 0.0;
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            const double sign = (i == 0u) ? 1.0 : -1.0;
            s.a_nm_s2_m[i] = 12.5 + 0.1 * sign;
            s.b_nm_s2_m2[i] = sign * 0.3 * std::sin(th);
            s.c_nm_s_m[i] = 1.8;
            s.d_nm[i] = 0.01 * sign;
        }
        s.contact_rate_nominal = 1.5 + 0.1 * std::sin(th);
        s.contact_rate_optimal = with_optimal ? 1.0 : WMR_PLAN_RATE_CAP;
        s.limit_nominal = static_cast<double>(WMR_LIMIT_CODE(WMR_LIMIT_GRIP, k % 2u));
        s.limit_optimal = with_optimal ? static_cast<double>(WMR_LIMIT_CODE(WMR_LIMIT_NORMAL, k % 4u)) : 0.0;
    }
    tp.bytes.resize(wmr_plan_file_size(n));
    const long len = wmr_plan_serialize(&h, tp.samples.data(), tp.bytes.data(), tp.bytes.size());
    if (len != static_cast<long>(tp.bytes.size())) {
        tp.bytes.clear(); /* the tests assert on the size */
    }
    h.length_m = static_cast<double>(n - 1u) * h.ds_m;
    return tp;
}

#endif
