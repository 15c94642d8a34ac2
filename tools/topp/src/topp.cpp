/*
 * Time-optimal path parameterisation by reachability analysis (TOPP-RA,
 * Pham & Pham 2018) with exact controllable sets; docs/time-optimal.md.
 *
 * Variables per stage k: y = sdot_k >= 0 and u = sddot_k (constant on the
 * stage), x = y^2, x_{k+1} = x_k + 2 ds u. Every constraint at sample k has
 * the form  alpha u >= p(y)  (a lower bound on u),  gamma u <= q(y)  (an upper
 * bound) with alpha, gamma > 0 and p, q quadratics in y, or  Q(y) <= 0  (a
 * zero-inertia drive, a_i = 0). Eliminating u (Fourier-Motzkin) leaves, for
 * every pair of a lower and an upper bound, gamma p(y) - alpha q(y) <= 0: a
 * set of quadratic inequalities in y whose solution set is a union of
 * intervals bounded by their roots. That is the exact controllable set; no
 * linearisation of the viscous term c sdot = c sqrt(x) is needed.
 */
#include "wmr/topp.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdarg>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

namespace wmr {
namespace topp {
namespace {

struct Quad {
    double q2, q1, q0; /* q2 y^2 + q1 y + q0 */
    double eval(double y) const { return (q2 * y + q1) * y + q0; }
    double scale(double y) const { return (std::fabs(q2) * y + std::fabs(q1)) * y + std::fabs(q0); }
};

/* coef * u >= p(y) (lower) or coef * u <= p(y) (upper), coef > 0 */
struct Bound {
    double coef;
    Quad p;
    int origin; /* 0 acceleration cap, 1 + i drive i, 3 next controllable set */
};

struct Interval {
    double lo, hi; /* in sdot [m/s], lo <= hi */
};

constexpr int kOriginAccel = 0;
constexpr int kOriginNext = 3;
constexpr double kRelTol = 1e-12;

/* The constraints of one sample that do not depend on the next stage. */
struct Sample {
    std::array<Bound, 3> lower{};
    std::array<Bound, 3> upper{};
    std::array<Quad, 2 * kDrives> pure{};
    std::size_t n_lower = 0, n_upper = 0, n_pure = 0;
};

bool is_zero(double v)
{
    return !(std::fabs(v) > 0.0);
}

void build_sample(const Problem &p, std::size_t k, double lo_nm, double hi_nm, Sample *s)
{
    s->n_lower = s->n_upper = s->n_pure = 0;
    s->lower[s->n_lower++] = Bound{1.0, Quad{0.0, 0.0, -p.sddot_max_m_s2}, kOriginAccel};
    s->upper[s->n_upper++] = Bound{1.0, Quad{0.0, 0.0, p.sddot_max_m_s2}, kOriginAccel};
    for (std::size_t i = 0; i < kDrives; ++i) {
        const double a = p.a_nm_s2_m[k][i], b = p.b_nm_s2_m2[k][i], c = p.c_nm_s_m[k][i], d = p.d_nm[k][i];
        const int origin = 1 + static_cast<int>(i);
        if (a > 0.0) {
            /* lo <= a u + b y^2 + c y + d <= hi */
            s->lower[s->n_lower++] = Bound{a, Quad{-b, -c, lo_nm - d}, origin};
            s->upper[s->n_upper++] = Bound{a, Quad{-b, -c, hi_nm - d}, origin};
        } else if (a < 0.0) {
            s->lower[s->n_lower++] = Bound{-a, Quad{b, c, d - hi_nm}, origin};
            s->upper[s->n_upper++] = Bound{-a, Quad{b, c, d - lo_nm}, origin};
        } else {
            /* zero inertia: the torque does not depend on u; a bound on y alone */
            s->pure[s->n_pure++] = Quad{b, c, d - hi_nm};
            s->pure[s->n_pure++] = Quad{-b, -c, lo_nm - d};
        }
    }
}

bool holds(const Quad &q, double y)
{
    return q.eval(y) <= kRelTol * q.scale(y) + 1e-300;
}

/* Roots of q in (0, ymax), appended to roots. Numerically stable form. */
void add_roots(const Quad &q, double ymax, std::vector<double> *roots)
{
    auto keep = [&](double r) {
        if (std::isfinite(r) && r > 0.0 && r < ymax)
            roots->push_back(r);
    };
    if (!is_zero(q.q2)) {
        const double disc = q.q1 * q.q1 - 4.0 * q.q2 * q.q0;
        if (disc < 0.0)
            return;
        const double sq = std::sqrt(disc);
        const double t = -0.5 * (q.q1 + (q.q1 < 0.0 ? -sq : sq));
        if (is_zero(t)) {
            keep(0.0);
            return;
        }
        keep(t / q.q2);
        keep(q.q0 / t);
    } else if (!is_zero(q.q1)) {
        keep(-q.q0 / q.q1);
    }
}

/* Solution set in [0, ymax] of all conds (Q <= 0), merged into out (sorted,
 * disjoint after merge_sets). */
void solve_set(const std::vector<Quad> &conds, double ymax, std::vector<double> *scratch, std::vector<Interval> *out)
{
    scratch->clear();
    scratch->push_back(0.0);
    scratch->push_back(ymax);
    for (const Quad &q : conds)
        add_roots(q, ymax, scratch);
    std::sort(scratch->begin(), scratch->end());
    for (std::size_t j = 0; j + 1 < scratch->size(); ++j) {
        const double y0 = (*scratch)[j], y1 = (*scratch)[j + 1];
        if (!(y1 > y0))
            continue;
        const double mid = 0.5 * (y0 + y1);
        const bool ok = std::all_of(conds.begin(), conds.end(), [&](const Quad &q) { return holds(q, mid); });
        if (!ok)
            continue;
        if (!out->empty() && !(out->back().hi < y0)) {
            out->back().hi = std::max(out->back().hi, y1);
        } else {
            out->push_back(Interval{y0, y1});
        }
    }
}

void merge_sets(std::vector<Interval> *set)
{
    std::sort(set->begin(), set->end(), [](const Interval &l, const Interval &r) { return l.lo < r.lo; });
    std::size_t w = 0;
    for (std::size_t r = 0; r < set->size(); ++r) {
        if (w > 0 && !((*set)[w - 1].hi < (*set)[r].lo)) {
            (*set)[w - 1].hi = std::max((*set)[w - 1].hi, (*set)[r].hi);
        } else {
            (*set)[w++] = (*set)[r];
        }
    }
    set->resize(w);
}

void add_pairs(const Sample &s, const Bound *extra_lo, const Bound *extra_hi, std::vector<Quad> *conds)
{
    conds->clear();
    for (std::size_t j = 0; j < s.n_pure; ++j)
        conds->push_back(s.pure[j]);
    auto pair = [&](const Bound &l, const Bound &h) {
        if (l.origin == h.origin)
            return; /* lo < hi makes these hold */
        /* l.coef u >= l.p and h.coef u <= h.p  <=>  h.coef l.p - l.coef h.p <= 0 */
        conds->push_back(Quad{h.coef * l.p.q2 - l.coef * h.p.q2, h.coef * l.p.q1 - l.coef * h.p.q1,
                              h.coef * l.p.q0 - l.coef * h.p.q0});
    };
    for (std::size_t j = 0; j < s.n_lower; ++j) {
        for (std::size_t m = 0; m < s.n_upper; ++m)
            pair(s.lower[j], s.upper[m]);
        if (extra_hi != nullptr)
            pair(s.lower[j], *extra_hi);
    }
    if (extra_lo != nullptr) {
        for (std::size_t m = 0; m < s.n_upper; ++m)
            pair(*extra_lo, s.upper[m]);
    }
}

/* Admissible u at speed y from the sample's own bounds. */
void u_range(const Sample &s, double y, double *u_lo, double *u_hi)
{
    double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < s.n_lower; ++j)
        lo = std::max(lo, s.lower[j].p.eval(y) / s.lower[j].coef);
    for (std::size_t j = 0; j < s.n_upper; ++j)
        hi = std::min(hi, s.upper[j].p.eval(y) / s.upper[j].coef);
    *u_lo = lo;
    *u_hi = hi;
}

/* Conditions Q(y1) <= 0 on the next speed y1 of a stage leaving sample k at
 * y0: acceleration cap and the limits at sample k, and with both_ends the
 * limits at sample k+1, all with u = (y1^2 - y0^2) / (2 ds). */
void next_conds(const Problem &p, std::size_t k, double y0, double lo_nm, double hi_nm, bool both_ends,
                std::vector<Quad> *conds)
{
    conds->clear();
    const double x0 = y0 * y0, h = 1.0 / (2.0 * p.ds_m), umax = p.sddot_max_m_s2;
    conds->push_back(Quad{h, 0.0, -h * x0 - umax});
    conds->push_back(Quad{-h, 0.0, h * x0 - umax});
    for (std::size_t i = 0; i < kDrives; ++i) {
        const double a = p.a_nm_s2_m[k][i];
        const double rest = (p.b_nm_s2_m2[k][i] * y0 + p.c_nm_s_m[k][i]) * y0 + p.d_nm[k][i];
        conds->push_back(Quad{a * h, 0.0, -a * h * x0 + rest - hi_nm});
        conds->push_back(Quad{-a * h, 0.0, a * h * x0 - rest + lo_nm});
        if (both_ends) {
            const double a1 = p.a_nm_s2_m[k + 1][i], b1 = p.b_nm_s2_m2[k + 1][i];
            const double c1 = p.c_nm_s_m[k + 1][i], d1 = p.d_nm[k + 1][i];
            conds->push_back(Quad{a1 * h + b1, c1, -a1 * h * x0 + d1 - hi_nm});
            conds->push_back(Quad{-(a1 * h + b1), -c1, a1 * h * x0 - d1 + lo_nm});
        }
    }
}

/* Largest y in the intersection of two sorted interval lists; -1 if empty. */
double max_common(const std::vector<Interval> &f, const Interval *g, std::size_t g_count)
{
    double best = -1.0;
    for (const Interval &a : f) {
        for (std::size_t j = 0; j < g_count; ++j) {
            const double lo = std::max(a.lo, g[j].lo), hi = std::min(a.hi, g[j].hi);
            if (lo <= hi)
                best = std::max(best, hi);
        }
    }
    return best;
}

void set_err(std::string *err, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
void set_err(std::string *err, const char *fmt, ...)
{
    if (err == nullptr)
        return;
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    std::vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    *err = buf;
}

int validate(const Problem &p, std::string *err)
{
    const std::size_t n = p.a_nm_s2_m.size();
    if (!(std::isfinite(p.ds_m) && p.ds_m > 0.0)) {
        set_err(err, "topp: ds_m = %g: must be finite and > 0", p.ds_m);
        return -EINVAL;
    }
    if (n < 2 || p.b_nm_s2_m2.size() != n || p.c_nm_s_m.size() != n || p.d_nm.size() != n) {
        set_err(err, "topp: sample counts a=%zu b=%zu c=%zu d=%zu: must be equal and >= 2", n, p.b_nm_s2_m2.size(),
                p.c_nm_s_m.size(), p.d_nm.size());
        return -EINVAL;
    }
    const struct {
        const char *name;
        const std::vector<std::array<double, kDrives>> *v;
    } fields[] = {
        {"a_nm_s2_m", &p.a_nm_s2_m}, {"b_nm_s2_m2", &p.b_nm_s2_m2}, {"c_nm_s_m", &p.c_nm_s_m}, {"d_nm", &p.d_nm}};
    for (const auto &f : fields) {
        for (std::size_t k = 0; k < n; ++k) {
            for (std::size_t i = 0; i < kDrives; ++i) {
                if (!std::isfinite((*f.v)[k][i])) {
                    set_err(err, "topp: sample %zu (s = %.6g m): %s[%zu] = %g: not finite", k,
                            static_cast<double>(k) * p.ds_m, f.name, i, (*f.v)[k][i]);
                    return -EINVAL;
                }
            }
        }
    }
    if (!(std::isfinite(p.tau_min_nm) && std::isfinite(p.tau_max_nm) && p.tau_min_nm < p.tau_max_nm)) {
        set_err(err, "topp: tau_min_nm = %g, tau_max_nm = %g: must be finite with tau_min < tau_max", p.tau_min_nm,
                p.tau_max_nm);
        return -EINVAL;
    }
    if (!(std::isfinite(p.margin_nm) && p.margin_nm >= 0.0 &&
          p.tau_min_nm + p.margin_nm < p.tau_max_nm - p.margin_nm)) {
        set_err(err, "topp: margin_nm = %g: must be >= 0 and leave a torque range inside [%g, %g] N m", p.margin_nm,
                p.tau_min_nm, p.tau_max_nm);
        return -EINVAL;
    }
    if (!(std::isfinite(p.sdot_max_m_s) && p.sdot_max_m_s > 0.0)) {
        set_err(err, "topp: sdot_max_m_s = %g: must be finite and > 0", p.sdot_max_m_s);
        return -EINVAL;
    }
    if (!(std::isfinite(p.sddot_max_m_s2) && p.sddot_max_m_s2 > 0.0)) {
        set_err(err, "topp: sddot_max_m_s2 = %g: must be finite and > 0", p.sddot_max_m_s2);
        return -EINVAL;
    }
    if (!(p.sdot_start_m_s >= 0.0 && p.sdot_start_m_s <= p.sdot_max_m_s)) {
        set_err(err, "topp: sdot_start_m_s = %g: must be in [0, sdot_max_m_s = %g]", p.sdot_start_m_s, p.sdot_max_m_s);
        return -EINVAL;
    }
    if (!(p.sdot_end_m_s >= 0.0 && p.sdot_end_m_s <= p.sdot_max_m_s)) {
        set_err(err, "topp: sdot_end_m_s = %g: must be in [0, sdot_max_m_s = %g]", p.sdot_end_m_s, p.sdot_max_m_s);
        return -EINVAL;
    }
    return 0;
}

/* A clear message for a sample where no acceleration keeps both drives
 * inside the limits at rest (the most common cause of infeasibility). */
int check_rest(const Problem &p, double lo_nm, double hi_nm, std::string *err)
{
    const std::size_t n = p.a_nm_s2_m.size();
    Sample s;
    for (std::size_t k = 0; k < n; ++k) {
        const double s_m = static_cast<double>(k) * p.ds_m;
        for (std::size_t i = 0; i < kDrives; ++i) {
            const double a = std::fabs(p.a_nm_s2_m[k][i]), d = p.d_nm[k][i];
            const double reach = a * p.sddot_max_m_s2;
            if (d - reach > hi_nm || d + reach < lo_nm) {
                set_err(err,
                        "topp: sample %zu (s = %.6g m): drive %zu at rest has d_nm = %g N m (a = %g, "
                        "|sddot| <= %g), cannot be brought inside the limits [%g, %g] N m (margin %g "
                        "included): infeasible",
                        k, s_m, i, d, p.a_nm_s2_m[k][i], p.sddot_max_m_s2, lo_nm, hi_nm, p.margin_nm);
                return -ERANGE;
            }
        }
        build_sample(p, k, lo_nm, hi_nm, &s);
        double u_lo = 0.0, u_hi = 0.0;
        u_range(s, 0.0, &u_lo, &u_hi);
        if (u_lo > u_hi + kRelTol * (std::fabs(u_lo) + std::fabs(u_hi))) {
            set_err(err,
                    "topp: sample %zu (s = %.6g m): at rest the drives need conflicting accelerations "
                    "(sddot >= %g and <= %g m/s^2) to stay inside [%g, %g] N m: infeasible",
                    k, s_m, u_lo, u_hi, lo_nm, hi_nm);
            return -ERANGE;
        }
    }
    return 0;
}

} // namespace

double torque_nm(const Problem &p, std::size_t k, std::size_t i, double sdot_m_s, double sddot_m_s2)
{
    return p.a_nm_s2_m[k][i] * sddot_m_s2 + p.b_nm_s2_m2[k][i] * sdot_m_s * sdot_m_s + p.c_nm_s_m[k][i] * sdot_m_s +
           p.d_nm[k][i];
}

double stage_time_s(double ds_m, double sdot0_m_s, double sdot1_m_s)
{
    const double sum = sdot0_m_s + sdot1_m_s;
    if (!(sum > 0.0))
        return std::numeric_limits<double>::infinity();
    return 2.0 * ds_m / sum;
}

double profile_duration_s(double ds_m, const std::vector<double> &sdot_m_s)
{
    double t = 0.0;
    for (std::size_t k = 0; k + 1 < sdot_m_s.size(); ++k)
        t += stage_time_s(ds_m, sdot_m_s[k], sdot_m_s[k + 1]);
    return t;
}

double max_violation_nm(const Problem &p, const std::vector<double> &sdot_m_s)
{
    const double lo = p.tau_min_nm + p.margin_nm, hi = p.tau_max_nm - p.margin_nm;
    double worst = 0.0;
    const std::size_t n = std::min(sdot_m_s.size(), p.a_nm_s2_m.size());
    for (std::size_t k = 0; k + 1 < n; ++k) {
        const double u = (sdot_m_s[k + 1] * sdot_m_s[k + 1] - sdot_m_s[k] * sdot_m_s[k]) / (2.0 * p.ds_m);
        for (std::size_t i = 0; i < kDrives; ++i) {
            const double tau = torque_nm(p, k, i, sdot_m_s[k], u);
            worst = std::max(worst, std::max(tau - hi, lo - tau));
            if (p.collocation == Collocation::kBothEnds) {
                const double tau1 = torque_nm(p, k + 1, i, sdot_m_s[k + 1], u);
                worst = std::max(worst, std::max(tau1 - hi, lo - tau1));
            }
        }
    }
    return worst;
}

namespace {
double midstage_violation(const Problem &p, const std::vector<double> &sdot_m_s, const std::vector<double> &u)
{
    const double lo = p.tau_min_nm + p.margin_nm, hi = p.tau_max_nm - p.margin_nm;
    double worst = 0.0;
    for (std::size_t k = 0; k + 1 < sdot_m_s.size(); ++k) {
        const double x = 0.5 * (sdot_m_s[k] * sdot_m_s[k] + sdot_m_s[k + 1] * sdot_m_s[k + 1]), y = std::sqrt(x);
        for (std::size_t i = 0; i < kDrives; ++i) {
            const double tau = 0.5 * (p.a_nm_s2_m[k][i] + p.a_nm_s2_m[k + 1][i]) * u[k] +
                               0.5 * (p.b_nm_s2_m2[k][i] + p.b_nm_s2_m2[k + 1][i]) * x +
                               0.5 * (p.c_nm_s_m[k][i] + p.c_nm_s_m[k + 1][i]) * y +
                               0.5 * (p.d_nm[k][i] + p.d_nm[k + 1][i]);
            worst = std::max(worst, std::max(tau - hi, lo - tau));
        }
    }
    return worst;
}
} // namespace

int solve(const Problem &p, Result *result, std::string *err)
{
    const auto t0 = std::chrono::steady_clock::now();
    if (result == nullptr) {
        set_err(err, "topp: result is null");
        return -EINVAL;
    }
    int rc = validate(p, err);
    if (rc != 0)
        return rc;
    const double lo_nm = p.tau_min_nm + p.margin_nm, hi_nm = p.tau_max_nm - p.margin_nm;
    rc = check_rest(p, lo_nm, hi_nm, err);
    if (rc != 0)
        return rc;

    const std::size_t n = p.a_nm_s2_m.size();
    const double ds = p.ds_m, ymax = p.sdot_max_m_s;

    /* Backward pass: controllable sets K_k (flat storage, offsets per sample). */
    std::vector<Interval> sets;
    sets.reserve(2 * n);
    std::vector<Interval> kk, part;
    std::vector<Quad> conds;
    std::vector<double> scratch;
    std::vector<Interval> fset;
    const bool both = p.collocation == Collocation::kBothEnds;
    Sample s;
    sets.push_back(Interval{p.sdot_end_m_s, p.sdot_end_m_s});
    /* sets are stored back to front; begin_of/count_of index them */
    std::vector<std::size_t> begin_of(n, 0), count_of(n, 0);
    begin_of[n - 1] = 0;
    count_of[n - 1] = 1;
    for (std::size_t k = n - 1; k-- > 0;) {
        build_sample(p, k, lo_nm, hi_nm, &s);
        kk.clear();
        for (std::size_t j = 0; j < count_of[k + 1]; ++j) {
            const Interval nx = sets[begin_of[k + 1] + j];
            const Bound next_lo{2.0 * ds, Quad{-1.0, 0.0, nx.lo * nx.lo}, kOriginNext};
            const Bound next_hi{2.0 * ds, Quad{-1.0, 0.0, nx.hi * nx.hi}, kOriginNext};
            add_pairs(s, &next_lo, &next_hi, &conds);
            part.clear();
            solve_set(conds, ymax, &scratch, &part);
            kk.insert(kk.end(), part.begin(), part.end());
        }
        merge_sets(&kk);
        if (both && !kk.empty()) {
            /* kk is the stage-start set, a superset; shrink each component to
             * the speeds from which a next speed in K_{k+1} also meets the
             * limits at sample k+1 (assumed an interval per component; if it
             * is not, the forward pass falls back and reports the excess). */
            const Interval *next = &sets[begin_of[k + 1]];
            const std::size_t next_count = count_of[k + 1];
            auto ok_at = [&](double y0) {
                next_conds(p, k, y0, lo_nm, hi_nm, true, &conds);
                fset.clear();
                solve_set(conds, ymax, &scratch, &fset);
                return max_common(fset, next, next_count) >= 0.0;
            };
            part.clear();
            for (const Interval &c : kk) {
                const double tol = 1e-13 * (1.0 + c.hi);
                double good = -1.0;
                if (ok_at(c.hi)) {
                    good = c.hi;
                } else {
                    for (int j = 0; j <= 16 && good < 0.0; ++j) {
                        const double y0 = c.lo + (c.hi - c.lo) * (1.0 - j / 16.0);
                        if (ok_at(y0))
                            good = y0;
                    }
                    if (good < 0.0)
                        continue; /* nothing of this component survives */
                    double bad = c.hi;
                    while (bad - good > tol) {
                        const double mid = 0.5 * (good + bad);
                        (ok_at(mid) ? good : bad) = mid;
                    }
                }
                const double top = good;
                double low = c.lo;
                if (!ok_at(c.lo)) {
                    double bad = c.lo, g = top;
                    while (g - bad > tol) {
                        const double mid = 0.5 * (g + bad);
                        (ok_at(mid) ? g : bad) = mid;
                    }
                    low = g;
                }
                part.push_back(Interval{low, top});
            }
            kk.swap(part);
        }
        if (kk.empty()) {
            set_err(err,
                    "topp: sample %zu (s = %.6g m): no speed from which the rest of the path can be "
                    "driven inside [%g, %g] N m, |sddot| <= %g m/s^2, sdot <= %g m/s and end at "
                    "sdot_end_m_s = %g: infeasible",
                    k, static_cast<double>(k) * ds, lo_nm, hi_nm, p.sddot_max_m_s2, ymax, p.sdot_end_m_s);
            return -ERANGE;
        }
        begin_of[k] = sets.size();
        count_of[k] = kk.size();
        sets.insert(sets.end(), kk.begin(), kk.end());
    }

    /* Forward pass: greedy largest next speed inside K_{k+1} (optimal for the
     * discrete problem, Pham & Pham 2018, Theorem 2). */
    Result r;
    r.sdot_m_s.assign(n, 0.0);
    r.sddot_m_s2.assign(n - 1, 0.0);
    r.t_s.assign(n, 0.0);
    double y = p.sdot_start_m_s;
    {
        bool inside = false;
        const double tol = 1e-9 * (1.0 + y);
        for (std::size_t j = 0; j < count_of[0]; ++j) {
            const Interval c = sets[begin_of[0] + j];
            if (y >= c.lo - tol && y <= c.hi + tol) {
                inside = true;
                y = std::min(std::max(y, c.lo), c.hi);
            }
        }
        if (!inside) {
            const Interval top = sets[begin_of[0] + count_of[0] - 1];
            set_err(err,
                    "topp: sdot_start_m_s = %g: not controllable at sample 0 (largest controllable set "
                    "[%g, %g] m/s): infeasible",
                    p.sdot_start_m_s, top.lo, top.hi);
            return -ERANGE;
        }
    }
    r.sdot_m_s[0] = y;
    for (std::size_t k = 0; k + 1 < n; ++k) {
        build_sample(p, k, lo_nm, hi_nm, &s);
        double u_lo = 0.0, u_hi = 0.0;
        u_range(s, y, &u_lo, &u_hi);
        if (u_lo > u_hi)
            u_lo = u_hi = 0.5 * (u_lo + u_hi); /* rounding at a set boundary */
        const double x = y * y;
        if (both) {
            next_conds(p, k, y, lo_nm, hi_nm, true, &conds);
            fset.clear();
            solve_set(conds, ymax, &scratch, &fset);
            const double y_next = max_common(fset, &sets[begin_of[k + 1]], count_of[k + 1]);
            if (y_next >= 0.0 && (y + y_next > 0.0 || k + 2 == n)) {
                const double y1 = (k + 2 == n) ? p.sdot_end_m_s : y_next;
                r.sdot_m_s[k + 1] = y1;
                r.sddot_m_s2[k] = (y1 * y1 - x) / (2.0 * ds);
                r.t_s[k + 1] = r.t_s[k] + stage_time_s(ds, y, y1);
                if (!std::isfinite(r.t_s[k + 1])) {
                    set_err(err,
                            "topp: sample %zu (s = %.6g m): the profile cannot leave rest inside the "
                            "limits: infeasible",
                            k, static_cast<double>(k) * ds);
                    return -ERANGE;
                }
                y = y1;
                continue;
            }
            /* rounding or a non-interval set: fall back to the stage-start rule */
        }
        double best_u = 0.0, best_gap = std::numeric_limits<double>::infinity();
        Interval best_c{0.0, 0.0};
        for (std::size_t j = count_of[k + 1]; j-- > 0;) {
            const Interval c = sets[begin_of[k + 1] + j];
            const double ul = (c.lo * c.lo - x) / (2.0 * ds), uh = (c.hi * c.hi - x) / (2.0 * ds);
            const double lo = std::max(ul, u_lo), hi = std::min(uh, u_hi);
            const double gap = lo - hi;
            if (gap < best_gap) {
                best_gap = gap;
                best_u = (gap <= 0.0) ? hi : (ul > u_hi ? ul : uh);
                best_c = c;
            }
            if (gap <= 0.0)
                break; /* highest feasible component: take its largest speed */
        }
        double y1 = std::sqrt(std::max(0.0, x + 2.0 * ds * best_u));
        y1 = std::min(std::max(y1, best_c.lo), best_c.hi);
        if (k + 2 == n)
            y1 = p.sdot_end_m_s;
        if (!(y + y1 > 0.0)) {
            set_err(err,
                    "topp: sample %zu (s = %.6g m): the profile cannot leave rest inside the limits "
                    "(largest admissible sddot at rest = %g m/s^2): infeasible",
                    k, static_cast<double>(k) * ds, u_hi);
            return -ERANGE;
        }
        r.sdot_m_s[k + 1] = y1;
        r.sddot_m_s2[k] = (y1 * y1 - x) / (2.0 * ds);
        r.t_s[k + 1] = r.t_s[k] + stage_time_s(ds, y, y1);
        y = y1;
    }
    r.duration_s = r.t_s[n - 1];
    for (std::size_t k = 0; k + 1 < n; ++k) {
        for (std::size_t i = 0; i < kDrives; ++i) {
            r.tau_peak_nm[i] =
                std::max(r.tau_peak_nm[i], std::fabs(torque_nm(p, k, i, r.sdot_m_s[k], r.sddot_m_s2[k])));
        }
    }
    r.max_violation_nm = max_violation_nm(p, r.sdot_m_s);
    r.midstage_violation_nm = midstage_violation(p, r.sdot_m_s, r.sddot_m_s2);
    r.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    *result = std::move(r);
    return 0;
}

} // namespace topp
} // namespace wmr
