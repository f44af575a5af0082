"""Clock-free MAVLink 2 protocol machinery shared by the vehicle and the ground station.

Every machine takes a decoded pymavlink message and ``now`` (seconds, any monotonic origin) and
returns the messages to send; timers run in ``poll(now)``. No sockets, clocks or threads inside:
the socket loop feeds bytes to a :class:`~autopilot.mavlink.intake.FrameIntake`, hands the messages
to the machines and packs their answers with an :class:`~autopilot.mavlink.wire.Encoder`.

Modules (each starts with its API):

* ``wire`` — the dialect (pymavlink ardupilotmega, MAVLink 2), Peer, Encoder, addressing
* ``intake``, ``sanity``, ``signing`` — defensive frame intake, plausibility checks, signing
* ``statustext`` — STATUSTEXT building and chunk reassembly
* ``param_wire``, ``params_server``, ``params_client`` — the parameter protocol
* ``link_monitor`` — heartbeat age, loss from sequence gaps, rates, lost/regained events
* ``mission_wire``, ``mission_server``, ``mission_client`` — the mission protocol
"""
