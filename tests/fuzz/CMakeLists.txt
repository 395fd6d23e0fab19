# The trajectory reader's libFuzzer target (clang only): .ci/run builds it with
# -DCRUMBLE_FUZZ=ON and runs it for a bounded time on the seed corpus in corpus/.
add_executable(crumble_fuzz_trajectory fuzz_trajectory.cpp)
target_link_libraries(crumble_fuzz_trajectory PRIVATE crumble::io)
target_link_options(crumble_fuzz_trajectory PRIVATE -fsanitize=fuzzer)

# The scene reader's target: corpus in scene_corpus/ (the scenes of scenes/
# and a few that exercise --set and particle files; see fuzz_scene.cpp).
add_executable(crumble_fuzz_scene fuzz_scene.cpp)
target_link_libraries(crumble_fuzz_scene PRIVATE crumble::io)
target_link_options(crumble_fuzz_scene PRIVATE -fsanitize=fuzzer)
