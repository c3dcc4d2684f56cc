"""rosbag2 bags of a mission, without rosbag2: write (crash-safe), read, recover, analyse.

writer   CrashSafeWriter: rosbags Writer (MCAP by default, sqlite3 by option), metadata version 8,
         message definitions embedded, rosidl's RIHS01 hashes; durable every flush interval
reader   Bag: read any rosbag2 bag rosbags reads; one-line ValueError naming the bag on failure
recover  recover(): complete a bag whose recorder was killed
mission  mission_result() / report(): flight.simulate.MissionResult and its summary from a bag
types    message definitions and type hashes (rosbags typestore + tether_deployer_msgs)
See docs/bags.md.
"""

from .reader import Bag
from .recover import recover
from .writer import METADATA_VERSION, RECORDING_FILE, STORAGES, CrashSafeWriter, qos_profile

__all__ = ["Bag", "CrashSafeWriter", "METADATA_VERSION", "RECORDING_FILE", "STORAGES",
           "qos_profile", "recover"]
