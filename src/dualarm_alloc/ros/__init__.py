"""ROS 2 bags in and out through ``rosbags``, no ROS install: ``dualarm_alloc[ros]``.

- :func:`write_bag`: a simulation as a rosbag2 (MCAP or sqlite3) of standard
  messages, its topics and frames in :mod:`dualarm_alloc.ros.bag`.
- :func:`replay`: a recorded motion's joint states run through an allocator
  and the statics audit (:mod:`dualarm_alloc.ros.replay`).

Importing this package needs nothing beyond the core; the functions raise
:class:`~dualarm_alloc.exceptions.ExtraNotInstalled` with the pip hint when
``rosbags`` is missing.
"""

from __future__ import annotations

from .bag import FRAME_NAMES, TOPICS, write_bag

__all__ = ["FRAME_NAMES", "TOPICS", "write_bag"]
