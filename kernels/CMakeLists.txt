# Header-only contact laws and small math: the pure functions every stage calls.
add_library(crumble_kernels INTERFACE)
add_library(crumble::kernels ALIAS crumble_kernels)
set_target_properties(crumble_kernels PROPERTIES EXPORT_NAME kernels)
target_include_directories(crumble_kernels INTERFACE $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/crumble>)
target_link_libraries(crumble_kernels INTERFACE crumble_options xsimd)
