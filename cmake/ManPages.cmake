# Man pages from the program's own --help (help2man, Debian's package): parzsweep(1) and one
# page per command, parzsweep-CMD(1), built with the program and installed to MANDIR/man1.
# The list of commands is main.cpp's; CI checks that every command `parzsweep --help` lists
# has its page (.ci/run, the Debian package stage).
set(PARZ_MAN_COMMANDS render policies strategies info scene convert demo profile simulate report sweep)
find_program(PARZ_HELP2MAN help2man)
if(NOT PARZ_HELP2MAN)
  message(STATUS "parzsweep: help2man not found, no man pages (scripts/bootstrap installs it)")
  return()
endif()
set(_pages "")
foreach(cmd "" ${PARZ_MAN_COMMANDS})
  if(cmd)
    set(page ${PROJECT_BINARY_DIR}/man/parzsweep-${cmd}.1)
  else()
    set(page ${PROJECT_BINARY_DIR}/man/parzsweep.1)
  endif()
  add_custom_command(OUTPUT ${page}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/man
    COMMAND ${CMAKE_COMMAND} -DPARZSWEEP=$<TARGET_FILE:parzsweep> -DCOMMAND=${cmd} -DOUT=${page}
            -DHELP2MAN=${PARZ_HELP2MAN} -P ${PROJECT_SOURCE_DIR}/cmake/man_page.cmake
    DEPENDS parzsweep ${PROJECT_SOURCE_DIR}/cmake/man_page.cmake
    COMMENT "man page ${page}" VERBATIM)
  list(APPEND _pages ${page})
endforeach()
add_custom_target(man_pages ALL DEPENDS ${_pages})
install(FILES ${_pages} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
