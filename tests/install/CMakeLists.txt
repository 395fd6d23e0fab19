# A project outside crumble that uses the installed package, as a user's
# would: find_package(crumble) and link crumble::io (tests/install_test.sh).
cmake_minimum_required(VERSION 3.25)
project(crumble_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(crumble 0.1 REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE crumble::io)
