# The shared library folder: one static library per subfolder, each globbing its own .cpp files.
# Dependencies point downwards only: util <- numerics <- plant/rotor/control/tpf <- design <- sim; link,
# monitor, config and dds stand beside them. control holds the run-time controllers, design the rig-specific
# synthesis and loop analysis that build them (amb_control does not depend on amb_design).
add_subdirectory(util)
add_subdirectory(numerics)
add_subdirectory(config)
add_subdirectory(plant)
add_subdirectory(rotor)
add_subdirectory(control)
add_subdirectory(tpf)
add_subdirectory(design)
add_subdirectory(link)
add_subdirectory(monitor)
add_subdirectory(dds)
add_subdirectory(sim)
