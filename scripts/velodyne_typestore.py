"""A rosbags typestore that knows the ROS Velodyne drivers' messages.

ROS 2 sqlite3 bags before Iron carry no message definitions, and rosbags knows only the
standard messages: `rosbags-convert` refuses a bag of `velodyne_msgs/msg/VelodyneScan`
("Type 'velodyne_msgs/msg/VelodyneScan' is unknown"). This module adds the two
definitions (velodyne_msgs/msg/*.msg beside it) to the Humble typestore, so that

    PYTHONPATH=scripts rosbags-convert --src BAG --dst BAG_mcap --dst-storage mcap \
        --src-typestore-ref velodyne_typestore:typestore

converts such a bag to MCAP, the definitions written into it, for dsgrid to read.
"""

import pathlib

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

typestore = get_typestore(Stores.ROS2_HUMBLE)
_here = pathlib.Path(__file__).resolve().parent / "velodyne_msgs" / "msg"
_types = {}
for _msg in sorted(_here.glob("*.msg")):
    _types.update(get_types_from_msg(_msg.read_text(), f"velodyne_msgs/msg/{_msg.stem}"))
typestore.register(_types)
