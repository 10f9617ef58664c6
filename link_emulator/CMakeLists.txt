# The link's realtime timing helpers, shared with bench/link_accuracy_bench.
add_library(amb_link_pacing STATIC realtime_pacing.cpp)
target_include_directories(amb_link_pacing PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amb_link_pacing PRIVATE amb_warnings)

add_executable(amb-link main.cpp link_app.cpp)
target_include_directories(amb-link PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(amb-link PRIVATE amb_link_pacing amb_sim amb_dds amb_link amb_warnings)
