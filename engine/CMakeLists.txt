add_library(crumble_engine
  breakage/breakage.cpp
  broad_phase.cpp
  forces.cpp
  integrator.cpp
  materials.cpp
  membrane.cpp
  morton.cpp
  particle_blocks.cpp
  oedometer.cpp
  packing.cpp
  simulation.cpp
  stability.cpp
  stress.cpp
  stress_sum.cpp
  triaxial.cpp
)
add_library(crumble::engine ALIAS crumble_engine)
set_target_properties(crumble_engine PROPERTIES EXPORT_NAME engine)
target_link_libraries(crumble_engine PUBLIC crumble::kernels TBB::tbb Eigen3::Eigen)
# GCC 12 warns that _mm512_undefined_pd (the unused source of a masked
# intrinsic inside xsimd's sqrt and gathers) "may be used uninitialized": a
# false report on code that reads nothing uninitialised (inlined into the
# wall kernel, GCC says "is used uninitialized" of the same operand).
set_source_files_properties(forces.cpp PROPERTIES COMPILE_OPTIONS "-Wno-maybe-uninitialized;-Wno-uninitialized;-ffp-contract=off")
# The kick's batches and single lanes, and the stress sum's registers and
# its scalar reference, must round alike: no multiply-add is fused in one
# and not the other.
set_source_files_properties(integrator.cpp stress_sum.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
