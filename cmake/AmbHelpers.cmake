# Helpers that keep each folder's CMakeLists.txt to a few lines.
#
# amb_add_library(NAME DEPS ...): a static library from every .cpp in the calling folder
# (globbed, so parallel work on separate files never edits the same CMakeLists.txt).
function(amb_add_library name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  if(_srcs)
    add_library(${name} STATIC ${_srcs})
    target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} PUBLIC ${ARG_DEPS} amb_warnings)
  else()
    # Header-only so far.
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} INTERFACE ${ARG_DEPS} amb_warnings)
  endif()
endfunction()

# amb_add_tests(FOLDER LIBS ...): one GoogleTest executable per tests/FOLDER/*_test.cpp,
# registered with ctest through gtest_discover_tests.
function(amb_add_tests folder)
  cmake_parse_arguments(ARG "" "" "LIBS;LABELS" ${ARGN})
  file(GLOB _tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/${folder}/*_test.cpp)
  foreach(_t ${_tests})
    get_filename_component(_n ${_t} NAME_WE)
    add_executable(${_n} ${_t})
    target_link_libraries(${_n} PRIVATE ${ARG_LIBS} amb_test_support GTest::gtest GTest::gtest_main)
    set(_labels ${folder})
    if(ARG_LABELS)
      list(APPEND _labels ${ARG_LABELS})
    endif()
    gtest_discover_tests(${_n}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
      PROPERTIES LABELS "${_labels}"
      DISCOVERY_TIMEOUT 60)
  endforeach()
endfunction()
