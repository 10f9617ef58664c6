amb_add_library(amb_plant DEPS amb_util amb_numerics amb_config amb_sundials)
