# The controller factory: an experiment's [controller] designed and configured (amb-shore, amb-sim).
amb_add_library(amb_sim DEPS amb_control amb_tpf amb_rotor amb_experiment amb_numerics amb_config)
