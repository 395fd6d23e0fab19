add_executable(crumble main.cpp run_command.cpp bench_command.cpp accuracy_sweep.cpp plot_command.cpp build_info.cpp replay_info.cpp replay_export.cpp
               replay_render.cpp replay_lineage.cpp replay_stats.cpp)
target_link_libraries(crumble PRIVATE crumble::io CLI11::CLI11 xsimd)
target_compile_definitions(crumble PRIVATE
  CRUMBLE_VERSION="${PROJECT_VERSION}" CRUMBLE_COMMIT="${CRUMBLE_COMMIT}"
  CRUMBLE_BUILD_TYPE="${CMAKE_BUILD_TYPE}" CRUMBLE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
