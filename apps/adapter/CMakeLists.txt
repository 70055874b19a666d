# parz::kernel_adapter — the kernel as a scheduling TileRenderer (header-only, at the edge).
add_library(parz_kernel_adapter INTERFACE)
add_library(parz::kernel_adapter ALIAS parz_kernel_adapter)
target_include_directories(parz_kernel_adapter INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(parz_kernel_adapter INTERFACE parz::sweep parz::scheduling)
