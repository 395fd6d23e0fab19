# Header-only contact laws and small math: the pure functions every stage calls.
add_library(crumble_kernels INTERFACE)
add_library(crumble::kernels ALIAS crumble_kernels)
target_include_directories(crumble_kernels INTERFACE ${CMAKE_SOURCE_DIR})
target_link_libraries(crumble_kernels INTERFACE crumble_options xsimd)
