"""Which of the suite's topics the recorder records, and the QoS each publisher offers.

The table of the suite's topics is nodes.topics (suite_topics, select_topics); this module is
the recorder's choice from it (its `topics` / `exclude` parameters, `mission --topics/--exclude`)
and each chosen topic's message class, type name and offered QoS as bag.writer.qos_profile
kwargs (what the bag stores), and the recorder's subscription that matches it. Used by
nodes.recorder, nodes.recorded_mission, the live view (nodes.view_topics) and cli.py.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .topics import Topic, message_class, select_topics
from .topics import suite_topics as table_topics

RECORD_DEPTH = 10000  # per topic: 1.25 s of a fast lockstep mission between drains


def topic_names(text) -> list[str]:
    """The names of a `topics` / `exclude` parameter (comma- or space-separated text)."""
    if not isinstance(text, str):
        return [str(n) for n in text]
    return [n for n in text.replace(",", " ").split() if n]


def recorded_topics(ros2_control_controller_name: str = "", only=(), exclude=()) -> list[Topic]:
    """The suite's topics the recorder records (nodes.topics.select_topics: a ValueError
    naming a name that is not one)."""
    return select_topics(table_topics(ros2_control_controller_name), only, exclude)


def _offered(profile: QoSProfile) -> dict:
    """A publisher's profile as qos_profile() kwargs (what the bag stores)."""
    return {"reliability": ("best_effort" if profile.reliability == ReliabilityPolicy.BEST_EFFORT
                            else "reliable"),
            "durability": ("transient_local"
                           if profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                           else "volatile"),
            "depth": int(profile.depth)}


def suite_topics(time_mode: str, ros2_control_controller_name: str = "", only=(),
                 exclude=()) -> list[tuple]:
    """(topic, message class, type name, publisher's offered QoS as qos_profile kwargs) of
    what the recorder records."""
    return [(t.name, message_class(t.type), t.type, _offered(t.profile(time_mode)))
            for t in recorded_topics(ros2_control_controller_name, only, exclude)]


def subscription_qos(offered: dict) -> QoSProfile:
    """The recorder's subscription for a publisher's offered QoS (qos_profile kwargs): its
    reliability and durability, with a deep history (RECORD_DEPTH) so a burst is queued."""
    best_effort = offered.get("reliability") == "best_effort"
    transient = offered.get("durability") == "transient_local"
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)
