// The frictional triaxial increments the FIRE-path tests share (test_heavier_masses.cpp,
// test_predictor.cpp): options that only shape a relaxation's path change, and what is checked is
// that every increment still ends balanced, at the same stress and volume.
#pragma once

#include "helpers.hpp"

namespace mphys {

constexpr double kJammed3FrictionalPressure = 4e-5;  // jammed3_frictional()'s P, the lateral stress here

/// Triaxial increments relaxed first, as deform's are: mu 0.5, lateral stress P, force and stress
/// tolerance `tolerance`, one thread (the caller sets the options under test).
MechanicsOptions frictional_triaxial_options(double tolerance = 1e-2);

struct TriaxialRun {
  State<3> state;
  long long fire_steps = 0;
};

/// `increments` triaxial increments of de from jammed3_frictional(). Each must converge and be
/// balanced over the whole packing, forces and torques, from the stored contacts alone
/// (max_particle_residual, without the engine): checked with EXPECTs.
TriaxialRun triaxial_from_jammed3_frictional(const MechanicsOptions& o, double de, int increments = 10);

/// EXPECT that two runs of the same increments end at the same axial stress (3 %) and volume (1e-4).
void expect_same_stress_and_volume(const State<3>& a, const State<3>& b);

}  // namespace mphys
