# parz::analysis — metrics, reports and simulation built from run traces. Depends on
# parz::scheduling (and on parz::sweep only for image error).
add_library(parz_analysis src/metrics.cpp src/report.cpp)
add_library(parz::analysis ALIAS parz_analysis)
set_target_properties(parz_analysis PROPERTIES EXPORT_NAME analysis OUTPUT_NAME parz_analysis)
target_include_directories(parz_analysis PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(parz_analysis PUBLIC parz::scheduling nlohmann_json::nlohmann_json PRIVATE parz::warnings)
install(TARGETS parz_analysis EXPORT ${PARZ_EXPORT_SWEEP}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
