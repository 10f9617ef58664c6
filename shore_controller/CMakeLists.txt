add_executable(amb-shore main.cpp shore_app.cpp)
target_include_directories(amb-shore PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(amb-shore PRIVATE amb_sim amb_dds amb_warnings)
