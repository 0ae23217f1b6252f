# exc_hal: contracts (CAN port, clock, encoders, valves), CAN protocol codecs, bus bindings.
# Depends on nothing of ours.
add_library(exc_hal
  src/joints.cpp
  src/clock.cpp)
add_library(exc::hal ALIAS exc_hal)
target_include_directories(exc_hal PUBLIC include)
exc_target_defaults(exc_hal)

# --- bindings ---
target_sources(exc_hal PRIVATE src/socketcan_port.cpp src/udp_tunnel_port.cpp src/can_port_factory.cpp)
