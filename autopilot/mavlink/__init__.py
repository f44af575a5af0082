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
* ``telemetry`` — per-link message intervals (SET_MESSAGE_INTERVAL, REQUEST_DATA_STREAM, one-shots)
* ``commands``, ``message_requests``, ``version``, ``mode_requests`` — COMMAND_LONG/INT → COMMAND_ACK,
  AUTOPILOT_VERSION, MAV_CMD_REQUEST_MESSAGE, DO_SET_MODE and SET_MODE
* ``router`` — delivers messages to the machines by id and target

Vehicle side: Router(ParamServer, MissionServer, CommandDispatcher, ModeRequests, TelemetryScheduler)
plus LinkMonitor.watching_gcs(); ground side: Router(ParamClient, MissionClient) plus
LinkMonitor.watching_vehicle(). ``tests/autopilot/mavlink/test_endpoints.py`` assembles both.
"""
