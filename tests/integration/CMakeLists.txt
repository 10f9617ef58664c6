# Integration tests: the real binaries as separate OS processes over DDS on this machine.
set(_bin ${CMAKE_BINARY_DIR}/bin)
foreach(_t run_lockstep run_realtime bad_input process_death restart)
  add_test(NAME integration_${_t} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/${_t}_test.sh ${_bin})
  set_tests_properties(integration_${_t} PROPERTIES LABELS integration TIMEOUT 300 RUN_SERIAL TRUE)
endforeach()

# amb-link killed and restarted mid-run (restart_test.sh's second case; the first kills amb-shore).
add_test(NAME integration_restart_link COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/restart_test.sh ${_bin} link)
set_tests_properties(integration_restart_link PROPERTIES LABELS "faults;integration" TIMEOUT 300 RUN_SERIAL TRUE)
# amb-rig stopped with SIGTERM mid-run: it lands the beam before it exits.
add_test(NAME integration_landing_signal COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/landing_signal_test.sh ${_bin})
set_tests_properties(integration_landing_signal PROPERTIES LABELS "faults;integration" TIMEOUT 300 RUN_SERIAL TRUE)
# amb-monitor killed and restarted mid-run: the rig and the shore undisturbed, the new monitor logs on.
add_test(NAME integration_restart_monitor COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/restart_test.sh ${_bin} monitor)
set_tests_properties(integration_restart_monitor PROPERTIES LABELS "faults;integration" TIMEOUT 300 RUN_SERIAL TRUE)

# The fault suite (configs/faults/, tools/amb_faults.py): the beam's every fault and two of the rotor's.
add_test(NAME faults_suite COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/faults_test.sh ${_bin})
set_tests_properties(faults_suite PROPERTIES LABELS "faults;integration" TIMEOUT 600 RUN_SERIAL TRUE)

# Issue 16's done-when figures: the displacement and the force regulator on short amb-sim runs.
add_test(NAME regulation_done_when COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/regulation_test.sh ${_bin})
set_tests_properties(regulation_done_when PROPERTIES LABELS integration TIMEOUT 600)

# Issue 17's rotor figure: the differential regulator on a shortened sweep in amb-sim, its design's report.
add_test(NAME dre_done_when COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/dre_test.sh ${_bin})
set_tests_properties(dre_done_when PROPERTIES LABELS integration TIMEOUT 600)
# Issue 17's beam figures: the unbalance that tilts the unregulated beam to 70-90 % of the rail at 1200 rpm,
# and the differential regulator's 1X over that, on a shortened run in amb-sim.
add_test(NAME dre_beam_done_when COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/dre_beam_test.sh ${_bin})
set_tests_properties(dre_beam_done_when PROPERTIES LABELS integration TIMEOUT 300)
# Issue 17's figure 6.3: the same on the plant's truth (state feedback, amb-sim only), refused by amb-run.
add_test(NAME dre_state_feedback COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/dre_state_test.sh ${_bin})
set_tests_properties(dre_state_feedback PROPERTIES LABELS integration TIMEOUT 600)

# `amb-design fallback`: the rig's fallback gains at another rate (NLopt's Nelder-Mead).
add_test(NAME design_fallback COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/design_fallback_test.sh ${_bin})
set_tests_properties(design_fallback PROPERTIES LABELS integration TIMEOUT 120)

# Rig, link and shore in three network namespaces joined by veth pairs (skips without the privilege).
add_test(NAME netns_three_hosts COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/netns_test.sh ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(netns_three_hosts PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 300 RUN_SERIAL TRUE)
add_test(NAME netns_three_hosts_discovery_server
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/netns_test.sh ${CMAKE_BINARY_DIR}/bin discovery_server)
set_tests_properties(netns_three_hosts_discovery_server PROPERTIES SKIP_RETURN_CODE 77 LABELS integration TIMEOUT 300 RUN_SERIAL TRUE)
add_test(NAME netns_three_hosts_secured
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/netns_test.sh ${CMAKE_BINARY_DIR}/bin secured)
set_tests_properties(netns_three_hosts_secured PROPERTIES SKIP_RETURN_CODE 77 LABELS "integration;security" TIMEOUT 300 RUN_SERIAL TRUE)

# What each process links (ELF NEEDED entries).
add_test(NAME linkage_of_the_processes COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/linkage_test.sh ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(linkage_of_the_processes PROPERTIES LABELS integration TIMEOUT 60)

# DDS Security: the set-up's refusals (no DDS run), and the rogue participant against the unsecured and the
# secured lockstep run (tcpdump captures on lo; amb-rogue from tests/CMakeLists.txt).
add_test(NAME security_config COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/security_config_test.sh ${_bin})
set_tests_properties(security_config PROPERTIES LABELS "integration;security" TIMEOUT 120)
add_test(NAME security_rogue COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/security_rogue_test.sh ${_bin})
set_tests_properties(security_rogue PROPERTIES LABELS "integration;security" TIMEOUT 400 RUN_SERIAL TRUE)

# [hardware] kind = "udp_io" against amb-io-sim (hardware_test.sh): clean, injected faults, a degraded link, a silent board,
# a stalled board (its emulator stopped for 30 ms), no board; a Comedi card that is not there; and the board in its own
# network namespace (hardware_netns_test.sh; skips without the privilege).
foreach(_c clean faults degraded silent sigterm stall absent comedi)
  add_test(NAME hardware_udp_${_c} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/hardware_test.sh ${_bin} ${_c})
  set_tests_properties(hardware_udp_${_c} PROPERTIES LABELS "hardware;integration" TIMEOUT 300 RUN_SERIAL TRUE)
endforeach()
add_test(NAME hardware_udp_netns COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/hardware_netns_test.sh ${_bin})
set_tests_properties(hardware_udp_netns PROPERTIES SKIP_RETURN_CODE 77 LABELS "hardware;integration" TIMEOUT 300 RUN_SERIAL TRUE)
