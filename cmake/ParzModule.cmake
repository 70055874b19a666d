# parz_add_module(NAME SOURCES ... [PUBLIC libs] [PRIVATE libs] EXPORT set [COMPILE_OPTIONS opts])
# One library module: target parz_NAME with alias parz::NAME, headers in NAME/include,
# the warnings target, and installation into the given export set.
function(parz_add_module name)
  cmake_parse_arguments(M "" "EXPORT" "SOURCES;PUBLIC;PRIVATE;COMPILE_OPTIONS" ${ARGN})
  add_library(parz_${name} ${M_SOURCES})
  add_library(parz::${name} ALIAS parz_${name})
  set_target_properties(parz_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME parz_${name})
  target_include_directories(parz_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_options(parz_${name} PRIVATE ${M_COMPILE_OPTIONS})
  target_link_libraries(parz_${name} PUBLIC ${M_PUBLIC} PRIVATE parz::warnings ${M_PRIVATE})
  install(TARGETS parz_${name} EXPORT ${M_EXPORT}
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()
