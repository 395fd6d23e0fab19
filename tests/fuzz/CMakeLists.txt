# The reader's libFuzzer target (clang only): .ci/run builds it with
# -DCRUMBLE_FUZZ=ON and runs it for a bounded time on the seed corpus in corpus/.
add_executable(crumble_fuzz_trajectory fuzz_trajectory.cpp)
target_link_libraries(crumble_fuzz_trajectory PRIVATE crumble::io)
target_link_options(crumble_fuzz_trajectory PRIVATE -fsanitize=fuzzer)
