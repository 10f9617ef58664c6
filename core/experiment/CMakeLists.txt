amb_add_library(amb_experiment DEPS amb_rig amb_link amb_config)
