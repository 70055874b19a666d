# cmake -DPARZSWEEP=EXE -DCOMMAND=NAME|"" -DOUT=FILE.1 -DHELP2MAN=EXE -P man_page.cmake
# One man page from the program's own --help (help2man): `parzsweep` itself, or one command
# (`parzsweep CMD --help`), named by the first line of that help.
if(COMMAND)
  set(help_args ${COMMAND} --help)
  set(prog_name "parzsweep-${COMMAND}")
else()
  set(help_args --help)
  set(prog_name "parzsweep")
endif()
execute_process(COMMAND ${PARZSWEEP} ${help_args} OUTPUT_VARIABLE help RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "man_page: `${PARZSWEEP} ${help_args}` exited ${rc}")
endif()
string(REGEX MATCH "^[^\n]*" name "${help}")
string(REGEX REPLACE "^parzsweep: " "" name "${name}")
string(REGEX REPLACE "\\.$" "" name "${name}")
list(JOIN help_args " " help_option)
execute_process(COMMAND ${HELP2MAN} --no-info --no-discard-stderr "--help-option=${help_option}"
                        --version-option=--version "--name=${name}" --output=${OUT}.tmp ${PARZSWEEP}
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "man_page: help2man failed for ${prog_name} (${rc})")
endif()
# help2man titles the page after the executable; a command's page is parzsweep-CMD
file(READ ${OUT}.tmp page)
if(COMMAND)
  string(REGEX REPLACE "\\.TH PARZSWEEP " ".TH PARZSWEEP-${COMMAND} " page "${page}")
  string(REGEX REPLACE "\n\\.SH NAME\nparzsweep " "\n.SH NAME\nparzsweep-${COMMAND} " page "${page}")
endif()
file(WRITE ${OUT} "${page}")
file(REMOVE ${OUT}.tmp)
