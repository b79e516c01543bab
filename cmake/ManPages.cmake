# Man pages made from each program's own --help and --version by help2man (Debian), so they
# cannot drift from the options; installed to share/man/man1. Without help2man there are none
# (scripts/install-deps.sh installs it).
find_program(RHEOVANE_HELP2MAN help2man)
if(NOT RHEOVANE_HELP2MAN)
  message(STATUS "help2man not found: no man pages (scripts/install-deps.sh installs it)")
  return()
endif()
set(RHEOVANE_MAN_PAGES "")
foreach(entry "rheovane|the technician's client of the vane rheometer daemon"
              "rheovaned|experiment control and data acquisition daemon of the vane rheometer"
              "rheovane-sim|run a DEM scene of the vane rheometer's emulated rig"
              "rheovane-guard|switch the shaker and motor off when rheovaned dies")
  string(REPLACE "|" ";" parts "${entry}")
  list(GET parts 0 program)
  list(GET parts 1 summary)
  set(page ${CMAKE_BINARY_DIR}/man/${program}.1)
  add_custom_command(OUTPUT ${page}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/man
    COMMAND ${RHEOVANE_HELP2MAN} --no-info --no-discard-stderr --section=1 "--name=${summary}"
            --output=${page} $<TARGET_FILE:${program}>
    DEPENDS ${program}
    COMMENT "man page ${program}.1 (help2man)" VERBATIM)
  list(APPEND RHEOVANE_MAN_PAGES ${page})
endforeach()
add_custom_target(man-pages ALL DEPENDS ${RHEOVANE_MAN_PAGES})
install(FILES ${RHEOVANE_MAN_PAGES} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
