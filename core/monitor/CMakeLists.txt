amb_add_library(amb_monitor DEPS amb_util amb_config amb_experiment amb_hdf5 nlohmann_json::nlohmann_json)
