amb_add_library(amb_sim DEPS amb_plant amb_rotor amb_control amb_design amb_link amb_monitor amb_config amb_numerics amb_idl)
