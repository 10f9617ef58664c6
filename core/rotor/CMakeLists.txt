amb_add_library(amb_rotor DEPS amb_plant amb_rig amb_numerics amb_config)
