# Copies the page (SRC) into DST, with the chart library's dist file (CHART) as vendor/chart.umd.min.js.
# A missing chart library (npm ci not run) stages the page anyway; the page then says so.
file(REMOVE_RECURSE "${DST}")
file(COPY "${SRC}/" DESTINATION "${DST}")
if(EXISTS "${CHART}")
  file(MAKE_DIRECTORY "${DST}/vendor")
  file(COPY_FILE "${CHART}" "${DST}/vendor/chart.umd.min.js")
else()
  message(WARNING "${CHART} is missing (run npm ci in web/): the page's charts will not draw")
endif()
file(TOUCH "${STAMP}")
