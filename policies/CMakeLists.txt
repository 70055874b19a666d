# parz::policies — the built-in scheduling policies, one file each, registered by name.
# Depends only on parz::scheduling.
add_library(parz_policies
  src/builtin.cpp src/static.cpp src/fifo.cpp src/priority_points.cpp
  src/work_stealing.cpp src/job_sharing.cpp src/timestamp_resplit.cpp)
add_library(parz::policies ALIAS parz_policies)
set_target_properties(parz_policies PROPERTIES EXPORT_NAME policies OUTPUT_NAME parz_policies)
target_include_directories(parz_policies PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(parz_policies PUBLIC parz::scheduling PRIVATE parz::warnings)
install(TARGETS parz_policies EXPORT ${PARZ_EXPORT_SCHEDULING}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
