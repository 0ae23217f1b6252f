# exc_hal: contracts (CAN port, clock, encoders, valves), CAN protocol codecs, in-memory bus,
# device drivers, bus bindings. Depends on nothing of ours.
add_library(exc_hal
  src/joints.cpp
  src/clock.cpp
  src/reject.cpp
  src/codec.cpp
  src/memory_bus.cpp
  src/controller_bus.cpp
  src/plant_bus.cpp)
add_library(exc::hal ALIAS exc_hal)
target_include_directories(exc_hal PUBLIC include)
exc_target_defaults(exc_hal)

# --- bindings ---
target_sources(exc_hal PRIVATE src/socketcan_port.cpp src/udp_tunnel_port.cpp src/can_port_factory.cpp
  src/posix_io.cpp)
