/*
 * The slipping plant's contact mechanics (docs/sim.md, "Slip"), as pure
 * functions so that each is tested alone (tests/sim/test_contact.cpp).
 *
 * Contacts are indexed as everywhere in the plant: 0 right driven wheel at
 * (+l_a, 0), 1 left at (-l_a, 0), 2 front caster at (0, +l_c), 3 rear caster
 * at (0, -l_c), in B (x right, y forward). No allocation, no state.
 */
#ifndef WMR_SIM_CONTACT_HPP
#define WMR_SIM_CONTACT_HPP

#include <array>

namespace wmr::sim::contact {

/* The four normal forces carrying the weight and the moments of the inertial
 * forces about the floor's axes through B. */
struct Support {
    std::array<double, 4> n{}; /* >= 0 [N] */
    double min_raw_n = 0.0;    /* least of the four-contact split, before a contact lifts */
    int lifted = -1;           /* the contact carried at 0 (three-contact split), or -1 */
    bool tipped = false;       /* the centre of pressure left the support polygon */
};

/* Minimum-norm split over the four contacts, sum_k n_k = weight,
 * sum_k x_k n_k = roll_nm, sum_k y_k n_k = pitch_nm; where one contact's
 * share would be negative it lifts and the three others carry the robot
 * (statically determinate); outside the rhombus of the contacts the robot
 * tips (then n is the clipped split, for the record). */
Support support(double weight_n, double roll_nm, double pitch_nm, double half_width_m, double caster_offset_m);

/* The part of the Delassus matrix J M^-1 J^T of the driven wheels' slip
 * velocities (s_0x, s_0y, s_1x, s_1y) in B: d_lat (= 1/m) is every entry
 * between the lateral slips (both are B's lateral speed), d_lon the diagonal
 * and d_cross the coupling of the two longitudinal slips; the rest is 0. */
struct Delassus {
    double d_lat = 0.0;
    double d_lon = 0.0;
    double d_cross = 0.0;
};

/* Coulomb friction at the two driven wheels over one step of h: the forces f
 * (f_0x, f_0y, f_1x, f_1y) with |f_i| <= limit_n[i] that make the slips after
 * the step, s = s_free + h D f, zero where they can (stick) and opposite to f
 * otherwise (slide). That is the minimum of 1/2 h f'Df + s_free'f over the two
 * discs (maximum dissipation), solved by block Gauss-Seidel with each disc
 * exact. f holds the warm start on entry. Returns the sweeps used. */
int solve_friction(double h, const Delassus &d, const double s_free[4], const double limit_n[2], double f[4]);

/* Friction used by the wheels, |f_i| / n_i, when both grip: the lateral force
 * f_0x + f_1x is split between them so that the larger of the two is least
 * (a rigid axle does not fix the split; the floor must give at least this).
 * A wheel without load uses 0 and carries no lateral force. */
std::array<double, 2> least_friction_used(const double f[4], const double n[2]);

} /* namespace wmr::sim::contact */

#endif /* WMR_SIM_CONTACT_HPP */
