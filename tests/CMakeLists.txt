find_package(Catch2 REQUIRED)
include(Catch)

add_executable(crumble_tests
  main.cpp
  contact_law_test.cpp
  impact_test.cpp
  energy_test.cpp
  stress_test.cpp
  broad_phase_test.cpp
  scene_test.cpp
  breakage_test.cpp
  servo_test.cpp
  triaxial_test.cpp
  membrane_test.cpp
  trajectory_test.cpp
  precision_test.cpp
  stability_test.cpp
  checkpoint_test.cpp
  kernel_test.cpp
  ensemble_test.cpp
)
target_link_libraries(crumble_tests PRIVATE crumble::io Catch2::Catch2)
target_compile_definitions(crumble_tests PRIVATE CRUMBLE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                           CRUMBLE_BINARY="$<TARGET_FILE:crumble>")
add_dependencies(crumble_tests crumble) # the killed-run test runs it
# A test name that matches nothing fails (a ";" in a name splits it in CMake).
catch_discover_tests(crumble_tests EXTRA_ARGS --warn NoTests)

# The command-line contract: exit codes, messages, nothing overwritten.
add_test(NAME cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:crumble>
         ${CMAKE_SOURCE_DIR})

# crumble sweep: seeds, kill and resume, failures, the Slurm scripts, bad input.
add_test(NAME sweep COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep_test.sh $<TARGET_FILE:crumble>
         ${CMAKE_SOURCE_DIR})

# A full disk during a run (a file size limit, and a small tmpfs where it may
# mount one): one line naming the file, outputs readable, --resume finishes.
add_test(NAME full_disk COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/full_disk_test.sh
         $<TARGET_FILE:crumble> ${CMAKE_SOURCE_DIR})
