add_library(crumble_engine
  breakage.cpp
  broad_phase.cpp
  forces.cpp
  integrator.cpp
  materials.cpp
  membrane.cpp
  oedometer.cpp
  packing.cpp
  simulation.cpp
  stability.cpp
  stress.cpp
  triaxial.cpp
)
add_library(crumble::engine ALIAS crumble_engine)
target_link_libraries(crumble_engine PUBLIC crumble::kernels TBB::tbb Eigen3::Eigen)
