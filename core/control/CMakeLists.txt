amb_add_library(amb_control DEPS amb_util amb_numerics amb_config)
