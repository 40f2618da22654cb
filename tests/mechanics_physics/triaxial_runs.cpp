#include "triaxial_runs.hpp"

#include <gtest/gtest.h>

namespace mphys {

MechanicsOptions frictional_triaxial_options(double tolerance) {
  MechanicsOptions o;
  o.reference_pressure = kJammed3FrictionalPressure;
  o.mu = 0.5;
  o.threads = 1;
  o.relaxation_first = true;
  o.tolerance = o.stress_tolerance = tolerance;
  return o;
}

TriaxialRun triaxial_from_jammed3_frictional(const MechanicsOptions& o, double de, int increments) {
  TriaxialRun r{jammed3_frictional()};
  Workspace<3> ws;
  for (int k = 0; k < increments; ++k) {
    const IncrementResult<3> ir = advance(r.state, StrainControl<3>::triaxial(de, kJammed3FrictionalPressure), o, ws);
    EXPECT_TRUE(ir.converged) << "increment " << k << ": " << ir.message;
    EXPECT_LE(max_particle_residual(r.state, o), o.tolerance * (1.0 + 1e-9)) << "increment " << k;
    r.fire_steps += ir.relaxation_steps;
  }
  return r;
}

void expect_same_stress_and_volume(const State<3>& a, const State<3>& b) {
  MechanicsOptions mo;
  mo.mu = 0.5;
  const Measures<3> ma = measure(a, mo), mb = measure(b, mo);
  EXPECT_NEAR(ma.stress(2, 2), mb.stress(2, 2), 3e-2 * mb.stress(2, 2));
  EXPECT_NEAR(a.box.volume(), b.box.volume(), 1e-4 * b.box.volume());
}

}  // namespace mphys
