amb_add_library(amb_design DEPS amb_control amb_numerics amb_plant amb_rotor amb_config amb_util)
