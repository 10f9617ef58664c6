# The shared library folder: one static library per subfolder, each globbing its own .cpp files.
# Dependencies point downwards only: util <- numerics <- plant/rotor/control/tpf <- sim; link, monitor,
# config and dds stand beside them.
add_subdirectory(util)
add_subdirectory(numerics)
add_subdirectory(config)
add_subdirectory(plant)
add_subdirectory(rotor)
add_subdirectory(control)
add_subdirectory(tpf)
add_subdirectory(link)
add_subdirectory(monitor)
add_subdirectory(dds)
add_subdirectory(sim)
