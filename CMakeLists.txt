cmake_minimum_required(VERSION 3.25)
project(crumble VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Off by default, so that a build runs on any x86-64 machine (SSE2 kernels);
# ON is the fast option for the machine that builds (AVX2, AVX-512 kernels).
option(CRUMBLE_NATIVE "Tune for the build machine's instruction set (-march=native)" OFF)
option(CRUMBLE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CRUMBLE_FUZZ "Build the trajectory and scene readers' libFuzzer targets (clang; implies ASan+UBSan)" OFF)
option(CRUMBLE_TESTS "Build the unit tests" ON)
option(CRUMBLE_BENCHMARKS "Build the kernel microbenchmarks" ON)

# Every dependency is a Debian package; nothing is downloaded at build time.
find_package(TBB REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(xtl REQUIRED)   # xsimd 8 links it
find_package(xsimd REQUIRED)
find_package(CLI11 REQUIRED)
find_package(zstd REQUIRED)
find_package(PNG REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json REQUIRED)

include(GNUInstallDirs)

# Flags every crumble target is built with. The instruction set is part of
# the installed package (its headers' SIMD batches must match the
# libraries'); the warnings are not.
add_library(crumble_options INTERFACE)
set_target_properties(crumble_options PROPERTIES EXPORT_NAME options)
target_compile_options(crumble_options INTERFACE $<BUILD_INTERFACE:-Wall -Wextra -Wpedantic>)
if(CRUMBLE_NATIVE)
  target_compile_options(crumble_options INTERFACE -march=native)
endif()
if(CRUMBLE_SANITIZE)
  # vptr is off: oneTBB's flow graph downcasts task objects that its own
  # (uninstrumented) library allocated, which the vptr check reports falsely.
  target_compile_options(crumble_options INTERFACE -fsanitize=address,undefined
                         -fno-sanitize=vptr -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(crumble_options INTERFACE -fsanitize=address,undefined)
endif()

if(CRUMBLE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CRUMBLE_FUZZ needs clang (CXX=clang++)")
  endif()
  target_compile_options(crumble_options INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                         -fno-sanitize=vptr -fno-omit-frame-pointer)
  target_link_options(crumble_options INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(kernels)
add_subdirectory(engine)
add_subdirectory(io)
add_subdirectory(apps)

if(CRUMBLE_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CRUMBLE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(CRUMBLE_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

# cmake --install: the crumble command, the scenes (where `crumble bench`
# finds its benchmark scenes), and the engine and io libraries with their
# headers and a package config, so that a project can
#   find_package(crumble) and link crumble::engine or crumble::io.
install(TARGETS crumble_options crumble_kernels crumble_core crumble_breakage crumble_boundaries
                crumble_simulation crumble_protocols crumble_engine crumble_io EXPORT crumbleTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/crumble)
foreach(dir kernels engine io)
  install(DIRECTORY ${dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/crumble/${dir}
          FILES_MATCHING PATTERN "*.hpp")
endforeach()
install(DIRECTORY scenes/ DESTINATION ${CMAKE_INSTALL_DATADIR}/crumble/scenes)
# The numpy reader, where Debian's python3 looks under /usr and /usr/local
# (lib/python3.X/dist-packages); another prefix needs PYTHONPATH.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND)
  set(CRUMBLE_PYTHON_DIR
      "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
      CACHE PATH "where cmake --install puts the python/crumble package, under the prefix")
  install(DIRECTORY python/crumble DESTINATION ${CRUMBLE_PYTHON_DIR} PATTERN "__pycache__" EXCLUDE)
endif()
set(crumble_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/crumble)
install(EXPORT crumbleTargets NAMESPACE crumble:: DESTINATION ${crumble_cmake_dir})
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/crumbleConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/crumbleConfig.cmake
                              INSTALL_DESTINATION ${crumble_cmake_dir})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/crumbleConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/crumbleConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/crumbleConfigVersion.cmake
        DESTINATION ${crumble_cmake_dir})
