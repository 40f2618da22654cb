#pragma once
// Strain increments sized by an error estimate (docs/adaptive-increments.md).
//
// The estimate of an increment is its contact turnover: the contacts made and broken in it over
// the contacts it started with. Measured against a fine path from the same state (bench/
// increment_error, docs/adaptive-increments.md), it predicts the increment's error in
// the stress ratio q/p, about one to one, along the whole triaxial test, better than the increment
// itself, the relative stress change, the non-affine displacement over the mean overlap and the
// contacts whose sliding changed: a step that makes and breaks many contacts at once skips the
// equilibria between, where each would have loaded, slid or opened in turn. It costs nothing (the
// engine counts the contacts made and broken) and grows as ~h^0.6.
//
// The controller is an ODE integrator's: an increment whose estimate exceeds reject_factor x the
// tolerance is undone and redone smaller; an accepted one sets the next h = h (safety x tolerance /
// estimate)^(1 / order), bounded by the growth and shrink limits and by [min_increment,
// max_increment]. Increments land on the requested snapshot strains and on the end: nothing is
// interpolated.

namespace granular::deform {

/// The settings of adaptive increments (DeformOptions::adaptive).
struct IncrementControl {
  double tolerance = 0.1;         // target of the estimate (contact turnover per increment)
  double min_increment = 1e-5;    // no increment smaller (then accepted whatever its estimate)
  double max_increment = 5e-3;    // no increment larger
  double first_increment = 1e-4;  // the first increment after the consolidation
  double reject_factor = 2.0;     // an estimate above this x tolerance: undo, redo smaller
  double safety = 0.9;            // the next increment aims at this x tolerance
  double order = 0.6;             // the estimate grows as h^order (measured)
  double max_growth = 2.0;        // the next increment at most this x the last
  double max_shrink = 0.2;        // ... and at least this x

  /// Throws std::invalid_argument naming the option and its bad value.
  void validate() const;
};

/// The next increment after one of size h with estimate e (e <= 0: the largest growth).
double next_increment(const IncrementControl& c, double h, double e);

/// The increment to take with h wanted and `left` control strain to the next stop (a snapshot
/// strain or the end): the whole of what is left if it fits (within 1e-9), half of it if two
/// increments would otherwise leave a sliver, else h.
double landed_increment(double h, double left);

/// The estimate of an increment: contacts made + broken over the contacts at its start (the
/// end's, less those made, plus those broken), 0 without contacts.
double turnover_estimate(int contacts_end, int made, int broken);

/// The estimate an increment of size h would have had, from one of size d with estimate e.
double estimate_at(const IncrementControl& c, double e, double d, double h);

}  // namespace granular::deform
