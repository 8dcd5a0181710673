# web: the pit-lane page. Staged into the build folder (the page's sources and the chart library's
# one dist file from node_modules, installed by `npm ci` from web/package-lock.json), which
# pitlane-server serves at / by default; the browser test drives it in Debian's chromium.
# Its own folder: the page is all that is there to serve (not this directory's CMake files).
set(PITLANE_WEB_STAGE "${CMAKE_CURRENT_BINARY_DIR}/page" CACHE INTERNAL "the staged web page")
file(GLOB_RECURSE PITLANE_WEB_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*")
set(PITLANE_CHART_DIST "${CMAKE_CURRENT_SOURCE_DIR}/node_modules/chart.js/dist/chart.umd.min.js")
set(PITLANE_WEB_DEPENDS ${PITLANE_WEB_SOURCES} "${CMAKE_CURRENT_SOURCE_DIR}/stage.cmake")
if(EXISTS "${PITLANE_CHART_DIST}")
  list(APPEND PITLANE_WEB_DEPENDS "${PITLANE_CHART_DIST}")
endif()
add_custom_command(
  OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/page.staged"
  COMMAND "${CMAKE_COMMAND}" -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/src -DDST=${PITLANE_WEB_STAGE} -DCHART=${PITLANE_CHART_DIST} -DSTAMP=${CMAKE_CURRENT_BINARY_DIR}/page.staged
          -P "${CMAKE_CURRENT_SOURCE_DIR}/stage.cmake"
  DEPENDS ${PITLANE_WEB_DEPENDS}
  COMMENT "Staging the web page in ${PITLANE_WEB_STAGE}"
  VERBATIM)
add_custom_target(web_stage ALL DEPENDS "${CMAKE_CURRENT_BINARY_DIR}/page.staged")

# The browser test (web.browser) is registered in tests/CMakeLists.txt.
