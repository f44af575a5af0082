"""rovgcs: the terminal ground station of the rov-l1 vehicle (Textual).

``rovgcs.cli`` is the entry point; ``rovgcs.app`` the app; ``rovgcs.source`` the telemetry-source
abstraction with its two implementations, ``rovgcs.live`` (MAVLink link worker) and
``rovgcs.replay`` (MCAP log); ``rovgcs.screens`` and ``rovgcs.widgets`` the UI.
"""
