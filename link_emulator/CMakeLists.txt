# The link's realtime timing helpers, shared with bench/link_accuracy_bench.
add_library(amb_link_pacing STATIC realtime_pacing.cpp)
target_include_directories(amb_link_pacing PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amb_link_pacing PRIVATE amb_warnings)

# The link's per-sample body, a library so that tests/loops drives it in-process.
add_library(amb_link_loop STATIC link_loop.cpp)
target_include_directories(amb_link_loop PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amb_link_loop PUBLIC amb_link_pacing amb_link amb_experiment amb_dds amb_warnings)

add_executable(amb-link main.cpp link_app.cpp)
target_link_libraries(amb-link PRIVATE amb_link_loop amb_experiment amb_dds amb_link amb_warnings)
