# deform (issue 4). test_deform: run-file layout and options (unit, no engine); test_deform_physics:
# the physics on small seeded packings generated on the fly (label "physics": Release only, not
# part of the sanitizer run).
granular_test(test_deform test_run_file.cpp)
target_link_libraries(test_deform PRIVATE granular_deform)

add_executable(test_deform_physics test_deform_physics.cpp)
target_link_libraries(test_deform_physics PRIVATE granular_deform GTest::gtest_main)
# The ones that pass run in `make test` (label engine); the rest (label physics, `make test-physics`).
# FrictionDilatancyStrengthAndCoordination runs in `make test` since session 10 (55 s on one core with
# relaxation first; it was in `physics`, passing since session 7, where its frictionless part became
# an ensemble-scatter test of the dilatancy rate; 145 s CPU, left out of make test for its time and
# because its r0 < r5 / 2 margin is 1.5 standard errors: see its comment). Measured on one core
# (OPENBLAS_NUM_THREADS=1, session 6): 3DTriaxial 36 s, 2DShear 15 s, PowerLaw 2 s, Resume 9 s,
# FrictionalConsolidation 25 s, LooseContracts 90 s; session 7: StepIsObjective 4.5 s,
# RigidRotation 41 s (rewritten: frictionless paths, first frictional increment, ensemble scatter):
# ~4 min in all, ~2 min on 2 cores.
# DenseDilatesLooseLessTowardsOneDensityDensePeaksAndSoftens is back in `make test` since session 10 (an ensemble
# of 4 seeds, 62 s on one core with relaxation first). It had gone to `physics` in session 9: on a Skylake-X
# machine its loose run stops at 3.96 % strain (reference BLAS; at 1.14 % with serial OpenBLAS),
# where every cut of one increment leaves Newton at a residual of 1.17e-6 and the run gives up,
# "no progress in 3 increments". HEAD before session 9 failed there the same way; the machine it
# was written on reached 5 %. The fragility is the frictional Newton's (docs/performance.md, Session 9).
# FireCycleFixesMeetTheToleranceInFewerSteps is in `make test` since session 26 (4 s): it had failed in
# `physics` unseen since deform's predictor (session 20) left its run without a FIRE cycle to restart;
# it now starts from the affine motion, as it was written for.
set(GRANULAR_DEFORM_PASSING
    "DeformPhysics/EquilibrateWays.*:DeformPhysics.PowerLawContactsAndMeanPressureTriaxial:DeformPhysics.ResumeFromCheckpointIsBitForBit:DeformPhysics.EveryConvergedIncrementIsInEquilibrium2DShear:DeformPhysics.FrictionalConsolidationKeepsThePreparedDensity:DeformPhysics.StepIsObjectiveResidualStiffnessAndStress:DeformPhysics.RigidRotationChangesNoInvariant:DeformPhysics.DenseDilatesLooseLessTowardsOneDensityDensePeaksAndSoftens:DeformPhysics.FrictionDilatancyStrengthAndCoordination:DeformPhysics.LooserToleranceRelaxesLessAndIsMet:DeformPhysics.ShortRelaxationIsCutBeforeNewtonTakesOver:DeformPhysics.NearMissThatCuttingCannotCureIsKeptAndFlagged:DeformPhysics.LooseContractsAndHardensDenseDilatesAndSoftensToOneCriticalState:DeformPhysics.FireCycleFixesMeetTheToleranceInFewerSteps")
# One BLAS thread: CHOLMOD's supernodal factorisation rounds differently with more, and these runs
# follow round-off into different rearrangements (measured with 2 OpenBLAS threads: the mu_prep = 0.3
# packing of seed 1 jams at phi 0.5471 instead of 0.5396 and consolidates to 0.5619, failing the
# 0.005 limit; the dense triaxial run of LooseContracts stalls before 5 %). The values in the tests'
# comments are for one thread.
gtest_discover_tests(test_deform_physics DISCOVERY_TIMEOUT 60 TEST_FILTER "${GRANULAR_DEFORM_PASSING}"
                     PROPERTIES LABELS engine TIMEOUT 900 ENVIRONMENT "OPENBLAS_NUM_THREADS=1")
gtest_discover_tests(test_deform_physics DISCOVERY_TIMEOUT 60 TEST_FILTER "-${GRANULAR_DEFORM_PASSING}"
                     PROPERTIES LABELS physics TIMEOUT 900 ENVIRONMENT "OPENBLAS_NUM_THREADS=1")
