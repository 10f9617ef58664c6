# Test support: the allocation counter (operator new replacement) and shared helpers.
add_library(amb_test_support STATIC support/alloc_counter.cpp)
target_include_directories(amb_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amb_test_support PUBLIC GTest::gtest)

amb_add_tests(util LIBS amb_util)
# The host probe's test also reads what amb-hostcheck says of it (tools/host_check.cpp).
target_link_libraries(host_probe_test PRIVATE amb_tools_common)
amb_add_tests(numerics LIBS amb_numerics)
amb_add_tests(config LIBS amb_config)
amb_add_tests(rig LIBS amb_rig)
amb_add_tests(plant LIBS amb_plant amb_backend)
amb_add_tests(backend LIBS amb_backend)
# The hardware backends: UDP frames, the UDP backend against the board emulator, Comedi through a fake card.
amb_add_tests(hardware LIBS amb_hardware amb_backend Threads::Threads)
amb_add_tests(rotor LIBS amb_rotor)
amb_add_tests(control LIBS amb_control amb_design amb_tpf amb_backend)
# The delay-margin test analyses experiment files (load_experiment, make_controller) and ISO 14839-3 zones.
target_link_libraries(delay_margin_test PRIVATE amb_design amb_experiment amb_monitor)
amb_add_tests(tpf LIBS amb_tpf)
amb_add_tests(link LIBS amb_link)
amb_add_tests(experiment LIBS amb_experiment amb_design)
amb_add_tests(monitor LIBS amb_monitor)
amb_add_tests(dds LIBS amb_dds)
# The rig's watchdog, fallback and handover; the fallback's loop on each rig's linear plant.
amb_add_tests(safety LIBS amb_safety amb_design amb_experiment amb_backend)
# The landing runs whole experiments through amb-sim and judges their logs.
target_link_libraries(landing_test PRIVATE amb_sim_runner amb_monitor)
# The per-sample bodies of amb-rig, amb-shore and amb-link, driven in-process against peer processes.
amb_add_tests(loops LIBS amb_rig_loop amb_shore_loop amb_link_loop amb_backend amb_design)
# The hostile participant of the DDS Security tests (tests/integration/security_rogue_test.sh), in bin/.
add_executable(amb-rogue support/rogue_participant.cpp)
target_link_libraries(amb-rogue PRIVATE amb_dds nlohmann_json::nlohmann_json amb_warnings)
add_subdirectory(integration)
