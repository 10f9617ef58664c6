# The shore's per-sample body, a library so that tests/loops drives it in-process.
add_library(amb_shore_loop STATIC shore_loop.cpp)
target_include_directories(amb_shore_loop PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amb_shore_loop PUBLIC amb_control amb_experiment amb_dds amb_warnings)

add_executable(amb-shore main.cpp shore_app.cpp)
target_link_libraries(amb-shore PRIVATE amb_shore_loop amb_design amb_experiment amb_dds amb_warnings)
