# The dashboard's files, copied beside rheovaned (build tree: daemon/web, where the daemon looks
# first) and installed to share/rheovane/web. The charting library comes from web/node_modules,
# which scripts/install-deps.sh fills with `npm ci` from the lockfile: nothing is downloaded here.
set(RHEOVANE_WEB_OUT ${PROJECT_BINARY_DIR}/daemon/web)
file(GLOB RHEOVANE_WEB_SOURCES CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
     ${CMAKE_CURRENT_SOURCE_DIR}/*.html ${CMAKE_CURRENT_SOURCE_DIR}/*.css ${CMAKE_CURRENT_SOURCE_DIR}/js/*.js)
set(RHEOVANE_UPLOT_DIST ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/uplot/dist)
set(RHEOVANE_WEB_LIBS uPlot.esm.js uPlot.min.css)

set(outputs)
foreach(f IN LISTS RHEOVANE_WEB_SOURCES)
  add_custom_command(OUTPUT ${RHEOVANE_WEB_OUT}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/${f} ${RHEOVANE_WEB_OUT}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${f} VERBATIM)
  list(APPEND outputs ${RHEOVANE_WEB_OUT}/${f})
endforeach()
if(EXISTS ${RHEOVANE_UPLOT_DIST}/uPlot.esm.js)
  foreach(f IN LISTS RHEOVANE_WEB_LIBS)
    add_custom_command(OUTPUT ${RHEOVANE_WEB_OUT}/lib/${f}
      COMMAND ${CMAKE_COMMAND} -E copy_if_different ${RHEOVANE_UPLOT_DIST}/${f} ${RHEOVANE_WEB_OUT}/lib/${f}
      DEPENDS ${RHEOVANE_UPLOT_DIST}/${f} VERBATIM)
    list(APPEND outputs ${RHEOVANE_WEB_OUT}/lib/${f})
  endforeach()
  add_custom_command(OUTPUT ${RHEOVANE_WEB_OUT}/lib/uPlot.LICENSE
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${RHEOVANE_UPLOT_DIST}/../LICENSE ${RHEOVANE_WEB_OUT}/lib/uPlot.LICENSE
    DEPENDS ${RHEOVANE_UPLOT_DIST}/../LICENSE VERBATIM)
  list(APPEND outputs ${RHEOVANE_WEB_OUT}/lib/uPlot.LICENSE)
else()
  message(WARNING "web/node_modules/uplot is missing: the dashboard will load without its charts. "
                  "Run scripts/install-deps.sh (it runs 'npm ci' in web/), then reconfigure.")
endif()
add_custom_target(rheovane_web ALL DEPENDS ${outputs})
add_dependencies(rheovaned rheovane_web)

include(GNUInstallDirs)
install(DIRECTORY ${RHEOVANE_WEB_OUT}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/rheovane/web)
