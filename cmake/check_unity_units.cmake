# ctest `build.unity_units`: every unity unit of the build (cmake/build_speed.cmake) includes
# its sources by their path from the checkout, and each such path is a file of the checkout — so
# a unit's text is the same in every clone and ccache's direct mode can hit it.
# Usage: cmake -DSOURCE_DIR=<checkout> -DBINARY_DIR=<build tree> -P check_unity_units.cmake
file(GLOB_RECURSE units ${BINARY_DIR}/*_unity_*.cpp)
list(FILTER units EXCLUDE REGEX "/CMakeFiles/")
list(LENGTH units count)
if(count EQUAL 0)
  message(FATAL_ERROR "no unity unit under ${BINARY_DIR} (is FOGRIG_UNITY on?)")
endif()
set(included 0)
foreach(unit IN LISTS units)
  file(STRINGS ${unit} lines REGEX "^#include ")
  foreach(line IN LISTS lines)
    if(NOT line MATCHES "^#include \"([^\"/][^\"]*)\"$")
      message(FATAL_ERROR "${unit}: '${line}' is not a path from the checkout")
    endif()
    if(NOT EXISTS ${SOURCE_DIR}/${CMAKE_MATCH_1})
      message(FATAL_ERROR "${unit}: ${CMAKE_MATCH_1} is not a file of the checkout")
    endif()
    math(EXPR included "${included} + 1")
  endforeach()
endforeach()
message(STATUS "${count} unity units, ${included} sources, every one by its path from the checkout")
