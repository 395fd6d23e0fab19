find_package(Catch2 REQUIRED)
# Kernel microbenchmarks (Catch2 BENCHMARK); not part of ctest: speed is
# measured here and by scene runs, never asserted by a unit test.
add_executable(crumble_kernel_bench kernel_bench.cpp)
target_link_libraries(crumble_kernel_bench PRIVATE crumble::io Catch2::Catch2)
target_compile_definitions(crumble_kernel_bench PRIVATE CRUMBLE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# The kernels' own false "uninitialized" reports from xsimd's AVX-512 sqrt
# and reductions (engine/CMakeLists.txt), from the machine-limits cases.
set_source_files_properties(kernel_bench.cpp PROPERTIES COMPILE_OPTIONS
                            "-Wno-maybe-uninitialized;-Wno-uninitialized")

# Broad phase against the size ratio (docs/performance.md).
add_executable(crumble_broad_phase_bench broad_phase_bench.cpp)
target_link_libraries(crumble_broad_phase_bench PRIVATE crumble::io)

# The time-step stability sweep behind docs/stability.md (minutes; not in ctest).
add_executable(crumble_stability_chart stability_chart.cpp)
target_link_libraries(crumble_stability_chart PRIVATE crumble::io)
