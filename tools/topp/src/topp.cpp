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
 *
 * Internally every constraint is a row  a u + p(y) <= 0  (Con): a > 0 is an
 * upper bound on u, a < 0 a lower one, a = 0 a bound on y alone; the two
 * torque limits of a drive and the caller's Problem::rows alike. Rows that
 * cannot bind anywhere in the box 0 <= y <= sdot_max, |u| <= sddot_max are
 * dropped per sample (docs/time-optimal.md, "Pruning").
 */
#include "wmr/topp.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdarg>
#include <cstdint>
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

/* a u + p(y) <= 0. code: Result::binding code; group: constraints of one
 * group are never paired (the two limits of a drive: lo < hi makes them hold) */
struct Con {
    double a;
    Quad p;
    int code;
    int group;
    double ext = 0.0; /* set_extremes() */
    int order = 0;    /* place in for_each_con's order */
};

struct Interval {
    double lo, hi; /* in sdot [m/s], lo <= hi */
};

constexpr int kGroupAccel = -1;
constexpr int kGroupNext = -2;
constexpr int kGroupRow0 = 16; /* row j: kGroupRow0 + j; drive i: i */
constexpr double kRelTol = 1e-12;

/* The constraints of one sample that do not depend on the next stage,
 * split by the sign of a. */
struct Sample {
    std::vector<Con> lower, upper, pure;
    void clear()
    {
        lower.clear();
        upper.clear();
        pure.clear();
    }
    void add(const Con &c)
    {
        if (c.a > 0.0) {
            upper.push_back(c);
        } else if (c.a < 0.0) {
            lower.push_back(c);
        } else {
            pure.push_back(c);
        }
    }
};

bool is_zero(double v)
{
    return !(std::fabs(v) > 0.0);
}

bool has_drives(const Problem &p)
{
    return !(p.a_nm_s2_m.empty() && p.b_nm_s2_m2.empty() && p.c_nm_s_m.empty() && p.d_nm.empty());
}

std::size_t sample_count(const Problem &p)
{
    if (has_drives(p) || p.rows_per_sample == 0)
        return p.a_nm_s2_m.size();
    return p.rows.size() / p.rows_per_sample;
}

/* Largest value of q on [lo, hi]. */
double quad_max(const Quad &q, double lo, double hi)
{
    double m = std::max(q.eval(lo), q.eval(hi));
    if (q.q2 < 0.0) {
        const double v = -q.q1 / (2.0 * q.q2);
        if (v > lo && v < hi)
            m = std::max(m, q.eval(v));
    }
    return m;
}

/* The row holds for every 0 <= y <= ymax, |u| <= umax: it cannot bind. */
bool never_binds(const Con &c, double ymax, double umax)
{
    /* margin kBindRelTol: at every point of the box the row's slack is then
     * above kBindRelTol of its scale there, so it can be no binding code either */
    const double reach = std::fabs(c.a) * umax;
    return quad_max(c.p, 0.0, ymax) + reach < -kBindRelTol * (reach + c.p.scale(ymax));
}

/* Drops the constraints that cannot bind for 0 <= y <= ymax, |u| <= umax
 * (ymax: the top of a set known to contain every speed still considered). */
void prune(Sample *s, double ymax, double umax)
{
    auto drop = [&](std::vector<Con> *v) {
        v->erase(std::remove_if(v->begin(), v->end(),
                                [&](const Con &c) { return c.group != kGroupAccel && never_binds(c, ymax, umax); }),
                 v->end());
    };
    drop(&s->lower);
    drop(&s->upper);
    drop(&s->pure);
}

/* Drive i's limits as rows: tau - hi <= 0 and lo - tau <= 0. */
void drive_cons(const Problem &p, std::size_t k, std::size_t i, double lo_nm, double hi_nm, Con out[2])
{
    const double a = p.a_nm_s2_m[k][i], b = p.b_nm_s2_m2[k][i], c = p.c_nm_s_m[k][i], d = p.d_nm[k][i];
    const int g = static_cast<int>(i);
    out[0] = Con{a, Quad{b, c, d - hi_nm}, bind_torque_max(i), g};
    out[1] = Con{-a, Quad{-b, -c, lo_nm - d}, bind_torque_min(i), g};
}

Con row_con(const Problem &p, std::size_t k, std::size_t j)
{
    const Row &r = p.rows[k * p.rows_per_sample + j];
    return Con{r.a, Quad{r.b, r.c, r.d}, static_cast<int>(j), kGroupRow0 + static_cast<int>(j)};
}

/* All constraints of sample k; with prune, without those that cannot bind. */
/* Calls f(con) for every constraint of sample k: the acceleration cap, the
 * drives' torque limits, the rows. */
template <class F> void for_each_con(const Problem &p, std::size_t k, double lo_nm, double hi_nm, F f)
{
    const double umax = p.sddot_max_m_s2;
    int order = 0;
    const auto emit = [&](Con c) {
        c.order = order++;
        f(c);
    };
    emit(Con{-1.0, Quad{0.0, 0.0, -umax}, kBindAccelCap, kGroupAccel});
    emit(Con{1.0, Quad{0.0, 0.0, -umax}, kBindAccelCap, kGroupAccel});
    if (has_drives(p)) {
        for (std::size_t i = 0; i < kDrives; ++i) {
            Con dc[2];
            drive_cons(p, k, i, lo_nm, hi_nm, dc);
            emit(dc[0]);
            emit(dc[1]);
        }
    }
    for (std::size_t j = 0; j < p.rows_per_sample; ++j)
        emit(row_con(p, k, j));
}

/* The constraints of sample k that can bind (never_binds). */
void build_sample(const Problem &p, std::size_t k, double lo_nm, double hi_nm, Sample *s)
{
    const double ymax = p.sdot_max_m_s, umax = p.sddot_max_m_s2;
    s->clear();
    for_each_con(p, k, lo_nm, hi_nm, [&](const Con &c) {
        if (c.group == kGroupAccel || !never_binds(c, ymax, umax))
            s->add(c);
    });
}

/* Bit of a constraint in a sample's keep mask (Sets::keep): the drives'
 * limits first, then the rows; the acceleration cap is always kept. */
std::size_t con_bit(const Con &c)
{
    return c.code >= 0 ? 2 * kDrives + static_cast<std::size_t>(c.code) : static_cast<std::size_t>(-c.code - 4);
}

void record_kept(const Sample &s, std::uint64_t *words)
{
    const std::vector<Con> *lists[] = {&s.lower, &s.upper, &s.pure};
    for (const std::vector<Con> *l : lists) {
        for (const Con &c : *l) {
            if (c.group != kGroupAccel)
                words[con_bit(c) / 64] |= std::uint64_t{1} << (con_bit(c) % 64);
        }
    }
}

/* Sample k with the constraints a mask recorded (the backward pass's). */
void build_sample_kept(const Problem &p, std::size_t k, double lo_nm, double hi_nm, const std::uint64_t *words,
                       Sample *s)
{
    s->clear();
    for_each_con(p, k, lo_nm, hi_nm, [&](const Con &c) {
        if (c.group == kGroupAccel || ((words[con_bit(c) / 64] >> (con_bit(c) % 64)) & 1u) != 0)
            s->add(c);
    });
}

bool holds(const Quad &q, double y)
{
    return q.eval(y) <= kRelTol * q.scale(y) + 1e-300;
}

/* Roots of q in (lo, hi), sorted, into r; returns their count. Numerically
 * stable form. */
int roots_in(const Quad &q, double lo, double hi, double r[2])
{
    int n = 0;
    auto keep = [&](double v) {
        if (std::isfinite(v) && v > lo && v < hi)
            r[n++] = v;
    };
    if (!is_zero(q.q2)) {
        const double disc = q.q1 * q.q1 - 4.0 * q.q2 * q.q0;
        if (disc < 0.0)
            return 0;
        const double sq = std::sqrt(disc);
        const double t = -0.5 * (q.q1 + (q.q1 < 0.0 ? -sq : sq));
        if (is_zero(t)) {
            keep(0.0);
            return n;
        }
        keep(t / q.q2);
        keep(q.q0 / t);
    } else if (!is_zero(q.q1)) {
        keep(-q.q0 / q.q1);
    }
    if (n == 2 && r[1] < r[0])
        std::swap(r[0], r[1]);
    return n;
}

/* restrict_set where q does not hold on all of the hull [lo, hi]: the hull
 * is cut at q's roots and each piece tested at its midpoint (q keeps its
 * sign inside a piece). */
void cut_set(const Quad &q, double lo, double hi, std::vector<Interval> *set, std::vector<Interval> *tmp)
{
    if (!(hi > lo)) {
        if (!holds(q, lo))
            set->clear();
        return;
    }
    double cut[4] = {lo, 0.0, 0.0, 0.0};
    const int nr = roots_in(q, lo, hi, &cut[1]);
    cut[nr + 1] = hi;
    Interval sol[3];
    int ns = 0;
    for (int j = 0; j <= nr; ++j) {
        const double y0 = cut[j], y1 = cut[j + 1];
        if (!(y1 > y0) || !holds(q, 0.5 * (y0 + y1)))
            continue;
        if (ns > 0 && !(sol[ns - 1].hi < y0)) {
            sol[ns - 1].hi = y1;
        } else {
            sol[ns++] = Interval{y0, y1};
        }
    }
    if (set->size() == 1) { /* one interval (the common case): in place */
        const Interval a = set->front();
        set->clear();
        for (int j = 0; j < ns; ++j) {
            const double l = std::max(a.lo, sol[j].lo), h = std::min(a.hi, sol[j].hi);
            if (l <= h)
                set->push_back(Interval{l, h});
        }
        return;
    }
    tmp->clear();
    for (const Interval &a : *set) {
        for (int j = 0; j < ns; ++j) {
            const double l = std::max(a.lo, sol[j].lo), h = std::min(a.hi, sol[j].hi);
            if (l <= h)
                tmp->push_back(Interval{l, h});
        }
    }
    set->swap(*tmp);
}

/* Shrinks *set (sorted, disjoint) to its points where q <= 0. O(|set|);
 * inline for the common case, q holding on the whole hull. */
inline void restrict_set(const Quad &q, std::vector<Interval> *set, std::vector<Interval> *tmp)
{
    if (set->empty())
        return;
    const double lo = set->front().lo, hi = set->back().hi;
    if (quad_max(q, lo, hi) <= kRelTol * q.scale(std::max(std::fabs(lo), std::fabs(hi))) + 1e-300)
        return;
    cut_set(q, lo, hi, set, tmp);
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

/* Admissible u at speed y from the sample's own bounds. */
void u_range(const Sample &s, double y, double *u_lo, double *u_hi)
{
    double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
    for (const Con &c : s.lower)
        lo = std::max(lo, -c.p.eval(y) / c.a);
    for (const Con &c : s.upper)
        hi = std::min(hi, -c.p.eval(y) / c.a);
    *u_lo = lo;
    *u_hi = hi;
}

/* Fourier-Motzkin condition of a lower (l.a < 0) and an upper (h.a > 0)
 * bound on u: -p_l / l.a <= -p_h / h.a  <=>  h.a p_l - l.a p_h <= 0. */
Quad pair_cond(const Con &l, const Con &h)
{
    return Quad{h.a * l.p.q2 - l.a * h.p.q2, h.a * l.p.q1 - l.a * h.p.q1, h.a * l.p.q0 - l.a * h.p.q0};
}

/* Con::ext of every constraint over [lo, hi]: for a lower bound on u the
 * largest value of the bound, for an upper one the smallest, for a bound on
 * y alone the largest p. A pair with l.ext <= h.ext holds on all of [lo, hi]
 * and need not be solved (docs/time-optimal.md, "Pruning"). */
void set_extremes(Sample *s, double lo, double hi)
{
    for (Con &c : s->lower)
        c.ext = quad_max(c.p, lo, hi) / -c.a;
    for (Con &c : s->upper)
        c.ext = -quad_max(c.p, lo, hi) / c.a;
    for (Con &c : s->pure)
        c.ext = quad_max(c.p, lo, hi);
}

/* The speeds at which the sample's own constraints leave some u (the
 * maximum-velocity curve is its top). Sets the sample's extremes over it. */
void static_set(Sample *s, double ymax, std::vector<Interval> *set, std::vector<Interval> *tmp)
{
    set->assign(1, Interval{0.0, ymax});
    for (const Con &c : s->pure)
        restrict_set(c.p, set, tmp);
    if (set->empty())
        return;
    set_extremes(s, set->front().lo, set->back().hi);
    for (const Con &l : s->lower) {
        for (const Con &h : s->upper) {
            if (set->empty())
                return;
            if (l.group != h.group && l.ext > h.ext)
                restrict_set(pair_cond(l, h), set, tmp);
        }
    }
}

/* Restricts a sample's static set to the speeds from which some admissible
 * u reaches the next speed interval nx (stage-start collocation). The
 * sample's extremes are over a hull of *set. */
void reach_set(const Sample &s, double ds, const Interval &nx, std::vector<Interval> *set, std::vector<Interval> *tmp)
{
    if (set->empty())
        return;
    const Con next_lo{-2.0 * ds, Quad{-1.0, 0.0, nx.lo * nx.lo}, kBindNone, kGroupNext};
    const Con next_hi{2.0 * ds, Quad{1.0, 0.0, -nx.hi * nx.hi}, kBindNone, kGroupNext};
    const double lo = set->front().lo, hi = set->back().hi;
    const double next_lo_max = (nx.lo * nx.lo - lo * lo) / (2.0 * ds),
                 next_hi_min = (nx.hi * nx.hi - hi * hi) / (2.0 * ds);
    for (const Con &l : s.lower) {
        if (set->empty())
            return;
        if (l.ext > next_hi_min)
            restrict_set(pair_cond(l, next_hi), set, tmp);
    }
    for (const Con &h : s.upper) {
        if (set->empty())
            return;
        if (next_lo_max > h.ext)
            restrict_set(pair_cond(next_lo, h), set, tmp);
    }
}

/* The next speeds y1 in next (K_{k+1}) of a stage leaving sample k at y0
 * with both ends collocated: sample k's constraints at (y0, u) and sample
 * k+1's at (y1, u), u = (y1^2 - y0^2) / (2 ds). Sample k's give an interval
 * of u, i.e. of y1^2; each of sample k+1's is a quadratic in y1. */
void next_set(const Sample &sk, const Sample &sk1, double ds, double y0, const Interval *next, std::size_t next_count,
              std::vector<Interval> *set, std::vector<Interval> *tmp)
{
    set->assign(next, next + next_count);
    if (std::any_of(sk.pure.begin(), sk.pure.end(), [&](const Con &c) { return !holds(c.p, y0); })) {
        set->clear();
        return;
    }
    double u_lo = 0.0, u_hi = 0.0;
    u_range(sk, y0, &u_lo, &u_hi);
    const double x0 = y0 * y0, h = 1.0 / (2.0 * ds);
    restrict_set(Quad{h, 0.0, -h * x0 - u_hi}, set, tmp);
    restrict_set(Quad{-h, 0.0, h * x0 + u_lo}, set, tmp);
    /* sk1's extremes are over the hull of next: a bound on u that the
     * interval [u_lo, u_hi] already keeps is skipped */
    auto restrict_by = [&](const Con &c) {
        const double ah = c.a * h;
        restrict_set(Quad{ah + c.p.q2, c.p.q1, -ah * x0 + c.p.q0}, set, tmp);
    };
    for (const Con &c : sk1.lower) {
        if (c.ext > u_lo && !set->empty())
            restrict_by(c);
    }
    for (const Con &c : sk1.upper) {
        if (c.ext < u_hi && !set->empty())
            restrict_by(c);
    }
    for (const Con &c : sk1.pure) {
        if (c.ext > 0.0 && !set->empty())
            restrict_by(c);
    }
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

std::string row_label(const Problem &p, std::size_t j)
{
    if (j < p.row_names.size())
        return p.row_names[j];
    return "row " + std::to_string(j);
}

int validate_drives(const Problem &p, std::string *err)
{
    const std::size_t n = p.a_nm_s2_m.size();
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
    return 0;
}

int validate_rows(const Problem &p, std::string *err)
{
    const std::size_t n = sample_count(p), m = p.rows_per_sample;
    if (p.rows.size() != n * m || n < 2) {
        set_err(err, "topp: rows.size() = %zu: must be n * rows_per_sample = %zu * %zu with n >= 2", p.rows.size(), n,
                m);
        return -EINVAL;
    }
    if (!p.row_names.empty() && p.row_names.size() != m) {
        set_err(err, "topp: row_names.size() = %zu: must be 0 or rows_per_sample = %zu", p.row_names.size(), m);
        return -EINVAL;
    }
    /* one branch-free pass (NaN fails the comparison) before the search for the first bad one */
    constexpr double kMax = std::numeric_limits<double>::max();
    bool finite = true;
    for (const Row &r : p.rows)
        finite &=
            (std::fabs(r.a) <= kMax) & (std::fabs(r.b) <= kMax) & (std::fabs(r.c) <= kMax) & (std::fabs(r.d) <= kMax);
    if (finite)
        return 0;
    for (std::size_t k = 0; k < n; ++k) {
        for (std::size_t j = 0; j < m; ++j) {
            const Row &r = p.rows[k * m + j];
            const double v[4] = {r.a, r.b, r.c, r.d};
            for (int f = 0; f < 4; ++f) {
                if (!std::isfinite(v[f])) {
                    set_err(err, "topp: sample %zu (s = %.6g m): row %zu (%s): %c = %g: not finite", k,
                            static_cast<double>(k) * p.ds_m, j, row_label(p, j).c_str(), "abcd"[f], v[f]);
                    return -EINVAL;
                }
            }
        }
    }
    return 0;
}

int validate(const Problem &p, std::string *err)
{
    if (!(std::isfinite(p.ds_m) && p.ds_m > 0.0)) {
        set_err(err, "topp: ds_m = %g: must be finite and > 0", p.ds_m);
        return -EINVAL;
    }
    int rc = (has_drives(p) || p.rows_per_sample == 0) ? validate_drives(p, err) : 0;
    if (rc == 0)
        rc = validate_rows(p, err);
    if (rc != 0)
        return rc;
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

/* A clear message for a row that no |sddot| <= sddot_max keeps at rest. */
int check_rest_rows(const Problem &p, std::size_t k, std::string *err)
{
    for (std::size_t j = 0; j < p.rows_per_sample; ++j) {
        const Row &r = p.rows[k * p.rows_per_sample + j];
        if (r.d - std::fabs(r.a) * p.sddot_max_m_s2 > 0.0) {
            set_err(err,
                    "topp: sample %zu (s = %.6g m): row %zu (%s) at rest has d = %g (a = %g, |sddot| <= %g), "
                    "cannot be brought to <= 0: infeasible",
                    k, static_cast<double>(k) * p.ds_m, j, row_label(p, j).c_str(), r.d, r.a, p.sddot_max_m_s2);
            return -ERANGE;
        }
    }
    return 0;
}

int check_rest_drives(const Problem &p, std::size_t k, double lo_nm, double hi_nm, std::string *err)
{
    for (std::size_t i = 0; i < kDrives && has_drives(p); ++i) {
        const double a = std::fabs(p.a_nm_s2_m[k][i]), d = p.d_nm[k][i];
        const double reach = a * p.sddot_max_m_s2;
        if (d - reach > hi_nm || d + reach < lo_nm) {
            set_err(err,
                    "topp: sample %zu (s = %.6g m): drive %zu at rest has d_nm = %g N m (a = %g, "
                    "|sddot| <= %g), cannot be brought inside the limits [%g, %g] N m (margin %g "
                    "included): infeasible",
                    k, static_cast<double>(k) * p.ds_m, i, d, p.a_nm_s2_m[k][i], p.sddot_max_m_s2, lo_nm, hi_nm,
                    p.margin_nm);
            return -ERANGE;
        }
    }
    return 0;
}

/* A clear message for a sample where no acceleration keeps every
 * constraint at rest (the most common cause of infeasibility). */
int check_rest(const Problem &p, double lo_nm, double hi_nm, std::string *err)
{
    const std::size_t n = sample_count(p);
    for (std::size_t k = 0; k < n; ++k) {
        int rc = check_rest_drives(p, k, lo_nm, hi_nm, err);
        if (rc == 0)
            rc = check_rest_rows(p, k, err);
        if (rc != 0)
            return rc;
        Con lo{}, hi{};
        double u_lo = -std::numeric_limits<double>::infinity(), u_hi = std::numeric_limits<double>::infinity();
        for_each_con(p, k, lo_nm, hi_nm, [&](const Con &c) {
            const double u = -c.p.q0 / c.a; /* y = 0 */
            if (c.a < 0.0 && u > u_lo) {
                u_lo = u;
                lo = c;
            } else if (c.a > 0.0 && u < u_hi) {
                u_hi = u;
                hi = c;
            }
        });
        if (u_lo > u_hi + kRelTol * (std::fabs(u_lo) + std::fabs(u_hi))) {
            set_err(err,
                    "topp: sample %zu (s = %.6g m): at rest the constraints need conflicting accelerations "
                    "(sddot >= %g m/s^2 by %s, <= %g m/s^2 by %s): infeasible",
                    k, static_cast<double>(k) * p.ds_m, u_lo, binding_name(p, lo.code).c_str(), u_hi,
                    binding_name(p, hi.code).c_str());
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

double row_value(const Problem &p, std::size_t k, std::size_t j, double sdot_m_s, double sddot_m_s2)
{
    const Row &r = p.rows[k * p.rows_per_sample + j];
    return r.a * sddot_m_s2 + r.b * sdot_m_s * sdot_m_s + r.c * sdot_m_s + r.d;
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
/* Row r at (y, x = y^2, u) of stage k, point t, into *w. */
void row_excess_point(const Row &r, std::size_t k, std::size_t j, double t, double x, double y, double u, RowExcess *w)
{
    const double v = r.a * u + r.b * x + r.c * y + r.d;
    if (!(v > 0.0))
        return;
    w->excess = std::max(w->excess, v);
    const double rel = v / (std::fabs(r.a * u) + std::fabs(r.b * x) + std::fabs(r.c * y) + std::fabs(r.d) + 1e-300);
    if (rel > w->relative) {
        w->relative = rel;
        w->stage = k;
        w->row = j;
        w->t = t;
    }
}

/* Row j of stage k at t in [0, 1]: coefficients and x = y^2 linear in s. */
void row_excess_at(const Problem &p, std::size_t k, std::size_t j, double t, double x0, double x1, double u,
                   RowExcess *w)
{
    const Row &r0 = p.rows[k * p.rows_per_sample + j], &r1 = p.rows[(k + 1) * p.rows_per_sample + j];
    const double s = 1.0 - t, x = s * x0 + t * x1, y = std::sqrt(std::max(0.0, x));
    const Row r{s * r0.a + t * r1.a, s * r0.b + t * r1.b, s * r0.c + t * r1.c, s * r0.d + t * r1.d};
    row_excess_point(r, k, j, t, x, y, u, w);
}
} // namespace

namespace {
/* row_excess over the rows of stage k into *w. */
void stage_row_excess(const Problem &p, const std::vector<double> &sdot_m_s, std::size_t k, std::size_t refine,
                      RowExcess *w)
{
    const bool both = p.collocation == Collocation::kBothEnds;
    const double x0 = sdot_m_s[k] * sdot_m_s[k], x1 = sdot_m_s[k + 1] * sdot_m_s[k + 1];
    const double u = (x1 - x0) / (2.0 * p.ds_m);
    /* the ends: the samples' own rows (t = 0, 1 of row_excess_at, the same numbers) */
    const double y0 = std::sqrt(std::max(0.0, x0)), y1 = std::sqrt(std::max(0.0, x1));
    for (std::size_t j = 0; j < p.rows_per_sample; ++j) {
        row_excess_point(p.rows[k * p.rows_per_sample + j], k, j, 0.0, x0, y0, u, w);
        if (both)
            row_excess_point(p.rows[(k + 1) * p.rows_per_sample + j], k, j, 1.0, x1, y1, u, w);
        for (std::size_t m = 1; m < refine; ++m)
            row_excess_at(p, k, j, static_cast<double>(m) / static_cast<double>(refine), x0, x1, u, w);
    }
}
} // namespace

RowExcess row_excess(const Problem &p, const std::vector<double> &sdot_m_s, std::size_t refine)
{
    RowExcess w;
    const std::size_t n = std::min(sdot_m_s.size(), sample_count(p));
    for (std::size_t k = 0; k + 1 < n; ++k)
        stage_row_excess(p, sdot_m_s, k, refine, &w);
    return w;
}

std::string binding_name(const Problem &p, int code)
{
    if (code >= 0)
        return row_label(p, static_cast<std::size_t>(code));
    switch (code) {
    case kBindNone: return "none";
    case kBindSpeedCap: return "speed cap";
    case kBindAccelCap: return "accel cap";
    default: break;
    }
    const int i = (-code - 4) / 2;
    return "drive " + std::to_string(i) + (((-code - 4) % 2 == 0) ? " tau_max" : " tau_min");
}

namespace {
double midstage_violation(const Problem &p, const std::vector<double> &sdot_m_s, const std::vector<double> &u)
{
    const double lo = p.tau_min_nm + p.margin_nm, hi = p.tau_max_nm - p.margin_nm;
    double worst = 0.0;
    for (std::size_t k = 0; k + 1 < sdot_m_s.size() && has_drives(p); ++k) {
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

/* Least relative slack of a sample's constraints at (y, u), taken in
 * for_each_con's order (each list keeps it), so that near ties resolve as
 * over all of them. The sample is pruned with the top of its K_k: a dropped
 * constraint has a relative slack above kBindRelTol at every y up to it
 * (never_binds) and could be no binding code. */
void least_slack(const Sample &s, double y, double u, double *best, int *code)
{
    const Con *at[] = {s.lower.data(), s.upper.data(), s.pure.data()};
    const Con *const end[] = {at[0] + s.lower.size(), at[1] + s.upper.size(), at[2] + s.pure.size()};
    for (;;) {
        int l = -1;
        for (int i = 0; i < 3; ++i) {
            if (at[i] != end[i] && (l < 0 || at[i]->order < at[l]->order))
                l = i;
        }
        if (l < 0)
            return;
        const Con &c = *at[l]++;
        const double au = c.a * u, v = au + c.p.eval(y), scale = std::fabs(au) + c.p.scale(y) + 1e-300;
        if (-v < *best * scale) { /* -v / scale < *best, the division only when it is */
            *best = -v / scale;
            *code = c.code;
        }
    }
}

/* Result::binding of stage k from its samples (sk, sk1: pruned as in the
 * forward pass). */
int stage_binding(const Problem &p, const Sample &sk, const Sample &sk1, double y0, double y1, double u)
{
    const bool both = p.collocation == Collocation::kBothEnds;
    const double ymax = p.sdot_max_m_s;
    double best = (ymax - y0) / ymax;
    int code = kBindSpeedCap;
    if (both && (ymax - y1) / ymax < best)
        best = (ymax - y1) / ymax;
    least_slack(sk, y0, u, &best, &code);
    if (both)
        least_slack(sk1, y1, u, &best, &code);
    return best < kBindRelTol ? code : kBindNone;
}

/* Controllable sets K_k, stored back to front in one vector. */
struct Sets {
    std::vector<Interval> all;
    std::vector<std::size_t> begin_of, count_of;
    std::vector<std::uint64_t> keep; /* per sample: the constraints that may bind (con_bit) */
    std::size_t words = 0;           /* of keep per sample */
    std::uint64_t *keep_of(std::size_t k) { return &keep[k * words]; }
    const std::uint64_t *keep_of(std::size_t k) const { return &keep[k * words]; }
    const Interval *at(std::size_t k) const { return &all[begin_of[k]]; }
};

/* The top of K_k, widened a little for rounding at the set boundary. */
double top_of(const Sets &sets, std::size_t k)
{
    return sets.at(k)[sets.count_of[k] - 1].hi * (1.0 + 1e-9);
}

struct Work {
    Sample cur, nxt;
    std::vector<Interval> stat, set, tmp, kk, part;
    int top_step = -1; /* the last search_top's passing step (-1: its top passed) */
};

/* Bisection between a passing and a failing speed, to tol; returns the
 * passing end. width(y) >= 0 is a pass (next_width). */
template <class Width> double bisect(double good, double bad, double tol, Width width)
{
    while (std::fabs(bad - good) > tol) {
        const double mid = 0.5 * (good + bad);
        (width(mid) >= 0.0 ? good : bad) = mid;
    }
    return good;
}

/* bisect() with the answers far from the boundary predicted: passes below
 * y_hat - e, fails above y_hat + e, the rest asked. When the final pair
 * then passes and fails as asked, every prediction was right for a
 * boundary that passes below and fails above it (as shrink_both_ends
 * assumes), and the result is bisect()'s; else bisect() itself. */
template <class Width> double bisect_predicted(double good, double bad, double tol, double y_hat, double e, Width width)
{
    double g = good, b = bad;
    bool g_asked = true, b_asked = true;
    while (std::fabs(b - g) > tol) {
        const double mid = 0.5 * (g + b);
        const bool ask = !(mid < y_hat - e) && !(mid > y_hat + e);
        const bool pass = ask ? width(mid) >= 0.0 : mid < y_hat;
        (pass ? g : b) = mid;
        (pass ? g_asked : b_asked) = ask;
    }
    if ((g_asked || width(g) >= 0.0) && (b_asked || width(b) < 0.0))
        return g;
    return bisect(good, bad, tol, width);
}

/* Step j of the step-down below c.hi: 8 tol 4^j below it, not below c.lo. */
double step_point(const Interval &c, double tol, int j)
{
    return std::max(c.lo, c.hi - std::ldexp(8.0 * tol, 2 * j));
}

/* The first passing step of the step-down from c.hi (-1: c.hi passes;
 * kNoStep: nothing down to c.lo passes), for a boundary that passes below
 * and fails above it, and the width there. The search starts at the hint
 * (the neighbouring sample's step; the both-ends top is usually as far
 * below the stage-start one there) and walks from it: the same step as
 * walking down from c.hi, in about two calls instead of the step's number. */
constexpr int kNoStep = -2;
template <class Width> int first_passing_step(const Interval &c, double tol, int hint, Width width, double *w_pass)
{
    const auto point = [&](int i) { return i < 0 ? c.hi : step_point(c, tol, i); };
    int j = (hint >= 0 && point(hint) > c.lo) ? hint : -1;
    double w = width(point(j));
    if (w >= 0.0) {
        for (; j >= 0; --j) {
            const double above = width(point(j - 1));
            if (above < 0.0)
                break;
            w = above;
        }
        *w_pass = w;
        return j;
    }
    for (;;) {
        if (!(point(j) > c.lo))
            return kNoStep; /* down to c.lo, nothing passed */
        *w_pass = width(point(++j));
        if (*w_pass >= 0.0)
            return j;
    }
}

/* The boundary above the passing point y0 (next set's width w0), from the
 * width's slope to a second passing point below it (one more call): the
 * width falls to 0 there, linearly to first order. -1 without a slope.
 * *e: how far off it may be, 1e-4 of the distance and tol / 2 (a wrong
 * guess costs a plain bisection: about 1 % of the searches on the
 * planner's problem). */
template <class Width> double predicted_top(const Interval &c, double tol, double y0, double w0, Width width, double *e)
{
    const double y1 = std::max(c.lo, y0 - 4.0 * (c.hi - y0));
    const double w1 = (y1 < y0) ? width(y1) : -1.0;
    const double slope = (w1 - w0) / (y0 - y1);
    if (!(w1 >= 0.0) || !(slope > 0.0))
        return -1.0;
    const double y_hat = y0 + w0 / slope;
    *e = 1e-4 * (y_hat - y0) + 0.5 * tol;
    return y_hat;
}

/* The largest passing speed of c (the both-ends top is usually within a few
 * ds of the stage-start one): the first passing step, then bisection up to
 * the step above it, its far answers predicted. -1 if nothing passes. */
template <class Width> double search_top(const Interval &c, double tol, int *step, Width width)
{
    double w_pass = 0.0;
    *step = first_passing_step(c, tol, *step, width, &w_pass);
    if (*step == kNoStep) {
        *step = -1;
        return -1.0;
    }
    if (*step < 0)
        return c.hi;
    const double good = step_point(c, tol, *step), bad = (*step == 0) ? c.hi : step_point(c, tol, *step - 1);
    double e = 0.0;
    const double y_hat = predicted_top(c, tol, good, w_pass, width, &e);
    if (y_hat < 0.0)
        return bisect(good, bad, tol, width);
    return bisect_predicted(good, bad, tol, y_hat, e, width);
}

/* The width of a set (its hull), < 0 when empty. */
double hull_width(const std::vector<Interval> &set)
{
    return set.empty() ? -1.0 : set.back().hi - set.front().lo;
}

/* kk is the stage-start set, a superset; shrink each component to the
 * speeds from which a next speed in K_{k+1} also meets the constraints at
 * sample k+1 (assumed an interval per component; if it is not, the forward
 * pass falls back and reports the excess). Speeds to 1e-11 relative, kept
 * on the passing side. */
void shrink_both_ends(double ds, const Interval *next, std::size_t next_count, Work *w)
{
    set_extremes(&w->nxt, next[0].lo, next[next_count - 1].hi);
    auto next_width = [&](double y0) {
        next_set(w->cur, w->nxt, ds, y0, next, next_count, &w->set, &w->tmp);
        return hull_width(w->set);
    };
    w->part.clear();
    for (const Interval &c : w->kk) {
        const double tol = 1e-11 * (1.0 + c.hi);
        const double top = search_top(c, tol, &w->top_step, next_width);
        if (top < 0.0)
            continue; /* nothing of this component survives */
        const double low = next_width(c.lo) >= 0.0 ? c.lo : bisect(top, c.lo, tol, next_width);
        w->part.push_back(Interval{low, top});
    }
    w->kk.swap(w->part);
}

int backward_pass(const Problem &p, double lo_nm, double hi_nm, Sets *sets, Work *w, std::string *err)
{
    const std::size_t n = sample_count(p);
    const bool both = p.collocation == Collocation::kBothEnds;
    sets->all.clear();
    sets->all.reserve(2 * n);
    sets->all.push_back(Interval{p.sdot_end_m_s, p.sdot_end_m_s});
    sets->begin_of.assign(n, 0);
    sets->count_of.assign(n, 0);
    sets->count_of[n - 1] = 1;
    sets->words = (2 * kDrives + p.rows_per_sample + 63) / 64;
    sets->keep.assign(n * sets->words, 0);
    build_sample(p, n - 1, lo_nm, hi_nm, &w->cur);
    record_kept(w->cur, sets->keep_of(n - 1));
    for (std::size_t k = n - 1; k-- > 0;) {
        std::swap(w->cur, w->nxt);
        prune(&w->nxt, top_of(*sets, k + 1), p.sddot_max_m_s2);
        build_sample(p, k, lo_nm, hi_nm, &w->cur);
        static_set(&w->cur, p.sdot_max_m_s, &w->stat, &w->tmp);
        if (!w->stat.empty())
            prune(&w->cur, w->stat.back().hi * (1.0 + 1e-9), p.sddot_max_m_s2);
        record_kept(w->cur, sets->keep_of(k));
        w->kk.clear();
        for (std::size_t j = 0; j < sets->count_of[k + 1] && !w->stat.empty(); ++j) {
            w->set = w->stat;
            reach_set(w->cur, p.ds_m, sets->at(k + 1)[j], &w->set, &w->tmp);
            w->kk.insert(w->kk.end(), w->set.begin(), w->set.end());
        }
        merge_sets(&w->kk);
        if (both && !w->kk.empty())
            shrink_both_ends(p.ds_m, sets->at(k + 1), sets->count_of[k + 1], w);
        if (w->kk.empty()) {
            set_err(err,
                    "topp: sample %zu (s = %.6g m): no speed from which the rest of the path can be "
                    "driven inside [%g, %g] N m and the rows, |sddot| <= %g m/s^2, sdot <= %g m/s and end "
                    "at sdot_end_m_s = %g: infeasible",
                    k, static_cast<double>(k) * p.ds_m, lo_nm, hi_nm, p.sddot_max_m_s2, p.sdot_max_m_s, p.sdot_end_m_s);
            return -ERANGE;
        }
        sets->begin_of[k] = sets->all.size();
        sets->count_of[k] = w->kk.size();
        sets->all.insert(sets->all.end(), w->kk.begin(), w->kk.end());
    }
    return 0;
}

/* sdot_start clamped into K_0, or -ERANGE. */
int start_speed(const Problem &p, const Sets &sets, double *y, std::string *err)
{
    *y = p.sdot_start_m_s;
    const double tol = 1e-9 * (1.0 + *y);
    for (std::size_t j = 0; j < sets.count_of[0]; ++j) {
        const Interval c = sets.at(0)[j];
        if (*y >= c.lo - tol && *y <= c.hi + tol) {
            *y = std::min(std::max(*y, c.lo), c.hi);
            return 0;
        }
    }
    const Interval top = sets.at(0)[sets.count_of[0] - 1];
    set_err(err,
            "topp: sdot_start_m_s = %g: not controllable at sample 0 (largest controllable set "
            "[%g, %g] m/s): infeasible",
            p.sdot_start_m_s, top.lo, top.hi);
    return -ERANGE;
}

/* Stage-start rule: the largest next speed in K_{k+1} an admissible u reaches. */
double next_speed_stage_start(const Sample &s, double ds, double y, const Interval *next, std::size_t next_count,
                              double *u_hi_out)
{
    double u_lo = 0.0, u_hi = 0.0;
    u_range(s, y, &u_lo, &u_hi);
    if (u_lo > u_hi)
        u_lo = u_hi = 0.5 * (u_lo + u_hi); /* rounding at a set boundary */
    *u_hi_out = u_hi;
    const double x = y * y;
    double best_u = 0.0, best_gap = std::numeric_limits<double>::infinity();
    Interval best_c{0.0, 0.0};
    for (std::size_t j = next_count; j-- > 0;) {
        const Interval c = next[j];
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
    const double y1 = std::sqrt(std::max(0.0, x + 2.0 * ds * best_u));
    return std::min(std::max(y1, best_c.lo), best_c.hi);
}

/* Stage k's binding code (from its samples in wk), peak torques and row
 * excess (into *w), as soon as the forward pass has made it: its samples'
 * rows are still in the cache. */
void summarise_stage(const Problem &p, const Work &wk, std::size_t k, Result *r, RowExcess *w)
{
    r->binding[k] = stage_binding(p, wk.cur, wk.nxt, r->sdot_m_s[k], r->sdot_m_s[k + 1], r->sddot_m_s2[k]);
    for (std::size_t i = 0; i < kDrives && has_drives(p); ++i) {
        r->tau_peak_nm[i] =
            std::max(r->tau_peak_nm[i], std::fabs(torque_nm(p, k, i, r->sdot_m_s[k], r->sddot_m_s2[k])));
    }
    stage_row_excess(p, r->sdot_m_s, k, 0, w);
}

int forward_pass(const Problem &p, double lo_nm, double hi_nm, const Sets &sets, Work *w, Result *r, RowExcess *excess,
                 std::string *err)
{
    const std::size_t n = sample_count(p);
    const bool both = p.collocation == Collocation::kBothEnds;
    const double ds = p.ds_m;
    double y = 0.0;
    const int rc = start_speed(p, sets, &y, err);
    if (rc != 0)
        return rc;
    r->sdot_m_s[0] = y;
    build_sample_kept(p, 0, lo_nm, hi_nm, sets.keep_of(0), &w->cur);
    prune(&w->cur, top_of(sets, 0), p.sddot_max_m_s2);
    for (std::size_t k = 0; k + 1 < n; ++k) {
        build_sample_kept(p, k + 1, lo_nm, hi_nm, sets.keep_of(k + 1), &w->nxt);
        prune(&w->nxt, top_of(sets, k + 1), p.sddot_max_m_s2);
        set_extremes(&w->nxt, sets.at(k + 1)[0].lo, sets.at(k + 1)[sets.count_of[k + 1] - 1].hi);
        double y1 = -1.0, u_hi = 0.0;
        if (both) {
            next_set(w->cur, w->nxt, ds, y, sets.at(k + 1), sets.count_of[k + 1], &w->set, &w->tmp);
            if (!w->set.empty() && (y + w->set.back().hi > 0.0 || k + 2 == n))
                y1 = w->set.back().hi;
            /* else rounding or a non-interval set: fall back to the stage-start rule */
        }
        if (y1 < 0.0)
            y1 = next_speed_stage_start(w->cur, ds, y, sets.at(k + 1), sets.count_of[k + 1], &u_hi);
        if (k + 2 == n)
            y1 = p.sdot_end_m_s;
        if (!(y + y1 > 0.0)) {
            set_err(err,
                    "topp: sample %zu (s = %.6g m): the profile cannot leave rest inside the limits "
                    "(largest admissible sddot at rest = %g m/s^2): infeasible",
                    k, static_cast<double>(k) * ds, u_hi);
            return -ERANGE;
        }
        r->sdot_m_s[k + 1] = y1;
        r->sddot_m_s2[k] = (y1 * y1 - y * y) / (2.0 * ds);
        r->t_s[k + 1] = r->t_s[k] + stage_time_s(ds, y, y1);
        summarise_stage(p, *w, k, r, excess);
        y = y1;
        std::swap(w->cur, w->nxt);
    }
    return 0;
}

/* The violations of a finished profile (the stages' figures: summarise_stage). */
void summarise(const Problem &p, const RowExcess &w, Result *r)
{
    const std::size_t n = r->sdot_m_s.size();
    r->duration_s = r->t_s[n - 1];
    r->max_violation_nm = max_violation_nm(p, r->sdot_m_s);
    r->max_row_violation = w.excess;
    r->midstage_violation_nm = midstage_violation(p, r->sdot_m_s, r->sddot_m_s2);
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
    Sets sets;
    Work w;
    rc = backward_pass(p, lo_nm, hi_nm, &sets, &w, err);
    if (rc != 0)
        return rc;
    /* Forward pass: greedy largest next speed inside K_{k+1} (optimal for the
     * discrete problem, Pham & Pham 2018, Theorem 2). */
    const std::size_t n = sample_count(p);
    Result r;
    r.sdot_m_s.assign(n, 0.0);
    r.sddot_m_s2.assign(n - 1, 0.0);
    r.t_s.assign(n, 0.0);
    r.binding.assign(n - 1, kBindNone);
    RowExcess excess;
    rc = forward_pass(p, lo_nm, hi_nm, sets, &w, &r, &excess, err);
    if (rc != 0)
        return rc;
    summarise(p, excess, &r);
    r.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    *result = std::move(r);
    return 0;
}

} // namespace topp
} // namespace wmr
