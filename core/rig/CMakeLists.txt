amb_add_library(amb_rig DEPS amb_util amb_config)
