# Hardware abstraction layer: the instrument interfaces, sample types and clocks that
# drivers and the virtual rig implement and the daemon consumes. Header-only, std only.
add_library(rheovane_hal INTERFACE)
add_library(rheovane::hal ALIAS rheovane_hal)
target_include_directories(rheovane_hal INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(rheovane_hal INTERFACE rheovane::settings Threads::Threads)
