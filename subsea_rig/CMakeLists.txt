add_executable(amb-rig main.cpp rig_app.cpp)
target_include_directories(amb-rig PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(amb-rig PRIVATE amb_sim amb_dds amb_warnings)
