add_executable(crumble main.cpp run_command.cpp sweep_definition.cpp sweep_command.cpp
               sweep_collect.cpp bench_command.cpp accuracy_sweep.cpp plot_command.cpp build_info.cpp replay_info.cpp replay_export.cpp
               replay_render.cpp replay_lineage.cpp replay_stats.cpp)
target_link_libraries(crumble PRIVATE crumble::io CLI11::CLI11 xsimd)
target_compile_definitions(crumble PRIVATE
  CRUMBLE_VERSION="${PROJECT_VERSION}"
  CRUMBLE_BUILD_TYPE="${CMAKE_BUILD_TYPE}" CRUMBLE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# The commit is read at build time, not at configure time (apps/commit.cmake).
add_custom_target(crumble_commit
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/build_commit.hpp -P ${CMAKE_CURRENT_SOURCE_DIR}/commit.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/build_commit.hpp)
add_dependencies(crumble crumble_commit)
target_include_directories(crumble PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
