add_library(amb_tools_common STATIC run_table.cpp host_check.cpp)
target_include_directories(amb_tools_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amb_tools_common PUBLIC amb_monitor amb_util nlohmann_json::nlohmann_json amb_warnings)

# The amb-sim loop: plant, lockstep cable and controller in one process (also driven by the tests).
add_library(amb_sim_runner STATIC sim_runner.cpp)
target_include_directories(amb_sim_runner PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amb_sim_runner PUBLIC amb_backend amb_design amb_safety amb_monitor amb_dds amb_link amb_warnings)

add_executable(amb-sim amb_sim_main.cpp)
target_link_libraries(amb-sim PRIVATE amb_sim_runner amb_tools_common CLI11::CLI11 spdlog::spdlog)

add_executable(amb-run amb_run_main.cpp)
target_link_libraries(amb-run PRIVATE amb_experiment amb_monitor amb_dds amb_tools_common CLI11::CLI11 spdlog::spdlog)

add_executable(amb-discovery-server amb_discovery_server_main.cpp)
target_link_libraries(amb-discovery-server PRIVATE amb_dds CLI11::CLI11 spdlog::spdlog amb_warnings)

add_executable(amb-design amb_design_main.cpp design_model.cpp design_tpf.cpp design_margin.cpp
  design_regulator.cpp design_fallback.cpp)
target_link_libraries(amb-design PRIVATE amb_rotor amb_design amb_tpf amb_monitor amb_safety amb_tools_common
                      CLI11::CLI11 spdlog::spdlog NLopt::nlopt)

# The UDP I/O board emulator for [hardware] kind = "udp_io" (core/hardware/io_board.hpp).
add_executable(amb-io-sim amb_io_sim_main.cpp)
target_link_libraries(amb-io-sim PRIVATE amb_hardware amb_backend CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)

# What this host gives a real-time loop, before a realtime run (core/util/host_probe.hpp).
add_executable(amb-hostcheck amb_hostcheck_main.cpp)
target_link_libraries(amb-hostcheck PRIVATE amb_tools_common CLI11::CLI11 spdlog::spdlog tomlplusplus::tomlplusplus)
