# Benchmarks. Every binary lands in BUILD/bin; bench/run_benchmarks.sh BUILD runs whichever exist.
# Google Benchmark ones define their own main (BENCHMARK_MAIN or a main of their own), so none links
# benchmark_main.

# Balancing-beam rig and controller cost at 2 kHz (run from the repository top: reads configs/rigs/beam.toml).
add_executable(beam_bench beam_bench.cpp)
target_link_libraries(beam_bench PRIVATE amb_design amb_control amb_backend benchmark::benchmark amb_warnings)

# The differential regulator's update (issue 17: p99 at most 30 us on the rotor's design model).
add_executable(dre_bench dre_bench.cpp)
target_link_libraries(dre_bench PRIVATE amb_design amb_control benchmark::benchmark amb_warnings)

# Link emulator's real-time path.
add_executable(link_bench link_bench.cpp)
target_link_libraries(link_bench PRIVATE amb_link benchmark::benchmark amb_warnings)

# Monitor: cost and memory flatness of the HDF5 sample log (a plain command; prints a ratio against a
# memcpy baseline measured in the same run).
add_executable(monitor_bench monitor_bench.cpp)
target_link_libraries(monitor_bench PRIVATE amb_monitor CLI11::CLI11 amb_warnings)

# Rotor rig: one 12 kHz sample of the nonlinear plant against the exact ZOH of the linear model.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/rotor_bench.cpp)
  add_executable(rotor_bench rotor_bench.cpp)
  target_link_libraries(rotor_bench PRIVATE amb_backend benchmark::benchmark amb_warnings)
endif()

# One DDS hop (shared memory and UDP-only) against a raw UDP socket ping-pong, two processes.
add_executable(dds_hop_bench dds_hop_bench.cpp)
target_link_libraries(dds_hop_bench PRIVATE amb_idl amb_util amb_dds fastrtps fastcdr CLI11::CLI11 nlohmann_json::nlohmann_json
                      Threads::Threads amb_warnings)

# The CPU a Deadline QoS would add to the control topics, against the profile as it is, in the same run.
add_executable(dds_deadline_bench dds_deadline_bench.cpp)
target_link_libraries(dds_deadline_bench PRIVATE amb_idl amb_dds fastrtps fastcdr CLI11::CLI11 Threads::Threads amb_warnings)

# Link: realtime delay accuracy (|experienced - configured| p50/p99/max, 0.2/0.5/1 ms) and CPU use at
# 12 kHz each way, against the real amb-link process (a plain command; see the file's header).
add_executable(link_accuracy_bench link_accuracy_bench.cpp)
target_link_libraries(link_accuracy_bench PRIVATE amb_link_pacing amb_experiment amb_dds CLI11::CLI11 nlohmann_json::nlohmann_json
                      spdlog::spdlog amb_warnings)

# Monitor end to end: the real amb-monitor process receiving every stream over DDS at 12 kHz from a feeder
# process, with its CPU and VmRSS sampled from /proc, against a take-and-discard DDS subscriber in the same
# run (a plain command; see the file's header).
add_executable(monitor_feed_bench monitor_feed_bench.cpp)
target_link_libraries(monitor_feed_bench PRIVATE amb_experiment amb_dds amb_monitor CLI11::CLI11 nlohmann_json::nlohmann_json
                      spdlog::spdlog amb_warnings)

# Rotor TPF controller update (both axes) against the same controller as a dense state space and the PID.
add_executable(tpf_bench tpf_bench.cpp)
target_link_libraries(tpf_bench PRIVATE amb_design amb_control amb_rotor benchmark::benchmark amb_warnings)

# [hardware] kind = "udp_io": the backend's exchange per sample against amb-io-sim, against a raw UDP round
# trip of the frames' sizes in the same run (a plain command; see the file's header).
add_executable(udp_exchange_bench udp_exchange_bench.cpp)
target_link_libraries(udp_exchange_bench PRIVATE amb_hardware amb_experiment amb_util CLI11::CLI11
                      nlohmann_json::nlohmann_json amb_warnings)
