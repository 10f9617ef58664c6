# The rig's per-sample body, a library so that tests/loops drives it in-process.
add_library(amb_rig_loop STATIC rig_loop.cpp)
target_include_directories(amb_rig_loop PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amb_rig_loop PUBLIC amb_plant amb_experiment amb_safety amb_dds amb_warnings)

add_executable(amb-rig main.cpp rig_app.cpp)
target_link_libraries(amb-rig PRIVATE amb_rig_loop amb_hardware amb_backend amb_experiment amb_dds amb_warnings)
