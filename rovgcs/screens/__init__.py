"""The four screens: dashboard, mission, parameters, inspector."""
