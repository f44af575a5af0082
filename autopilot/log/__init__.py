"""MCAP logging of runs: the recorder (``RunLogger``), the reader (``load_run``) and CSV export.

Topic names and schemas live in :mod:`autopilot.vocabulary.topics`; docs/logs.md describes the files.
"""

from autopilot.log.export import export_csv
from autopilot.log.payloads import (
    foxglove_time,
    log_record,
    mavlink_record,
    mission_record,
    params_record,
    statustext_record,
    tick_record,
)
from autopilot.log.reader import LogEvent, MissionRecord, NotMcapError, ParamHistory, Run, TopicData, load_run
from autopilot.log.writer import DEFAULT_LOG_DIR, LoggerStats, RunLogger, run_file_name

__all__ = [
    "DEFAULT_LOG_DIR",
    "LogEvent",
    "LoggerStats",
    "MissionRecord",
    "NotMcapError",
    "ParamHistory",
    "Run",
    "RunLogger",
    "TopicData",
    "export_csv",
    "foxglove_time",
    "load_run",
    "log_record",
    "mavlink_record",
    "mission_record",
    "params_record",
    "run_file_name",
    "statustext_record",
    "tick_record",
]
