"""The rig: the protocol between the rig adapter FMU and a rig's I/O server (PROTOCOL.md, protocol.{h,c}), the
server in C (rig_server/: watchdog, fault injection, the FMU and DAQ-stub drivers), the adapter's client
(rig_client.{h,c}; through ctypes: client.py), the emulator (``python -m hardware.emulator``) and the loopback
bench (``python -m hardware.bench``). The adapter FMU itself is fmus/rig_adapter/; a scenario selects it with
``plant.kind = "rig"`` (cosim/rig.py)."""
