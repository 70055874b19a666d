# parz::scheduling — the generic tile-scheduling framework. Knows nothing about volumes;
# depends only on oneTBB, so another tile renderer can use it through the installed package.
add_library(parz_scheduling src/rect.cpp src/registry.cpp src/executor.cpp)
add_library(parz::scheduling ALIAS parz_scheduling)
set_target_properties(parz_scheduling PROPERTIES EXPORT_NAME scheduling OUTPUT_NAME parz_scheduling)
target_include_directories(parz_scheduling PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(parz_scheduling PUBLIC TBB::tbb PRIVATE parz::warnings)
install(TARGETS parz_scheduling EXPORT ${PARZ_EXPORT_SCHEDULING}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
