"""Runs recorded as MCAP (ROS 2 profile), read back, replayed and plotted.

ROS-free apart from :mod:`.schema`'s ament-index lookup of installed ``.msg``
files; the recorder node and the replay publisher live in ``nodes/`` and
``cli/replay.py``. Format choices and timestamps: docs/recording.md.

| module      | what                                                               |
|-------------|--------------------------------------------------------------------|
| ``schema``  | complete ros2msg definition text of a type, as rosbag2 writes it    |
| ``mcap``    | the MCAP container writer: chunked, zstd, indexed, summary          |
| ``reader``  | MCAP reader with crash recovery, one clear error for bad files      |
| ``cdr``     | CDR decoder built from a ros2msg schema (no generated code needed)  |
| ``bag``     | rosbag2 folder layout: ``<run>/<run>_0.mcap`` + ``metadata.yaml``   |
| ``run``     | a recorded run as arrays: samples, truth, commands, firings         |
| ``figures`` | Fig. 4 and the phase portrait from a run                            |
"""
