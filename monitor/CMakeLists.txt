add_executable(amb-monitor main.cpp monitor_app.cpp)
target_include_directories(amb-monitor PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(amb-monitor PRIVATE amb_experiment amb_dds amb_monitor amb_safety amb_tools_common amb_warnings)
