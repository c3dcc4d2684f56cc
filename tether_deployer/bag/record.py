"""The mission a bag holds: its configuration, time mode and software versions, in three places.

A bag carries its mission's record (written by nodes.recorder, read by `report` and `plot`):
  metadata.yaml custom_data  CONFIG_KEY (the config as JSON), TIME_MODE_KEY, VERSIONS_KEY (JSON);
  the topic CONFIG_TOPIC     one std_msgs/String (latched: RELIABLE, TRANSIENT_LOCAL), its data
                             the JSON object {"mission_config", "time_mode", "versions"};
  MCAP only                  a Metadata record MCAP_METADATA_NAME holding the custom_data.
A converter keeps the messages but not always the rest (`rosbags-convert` writes no custom_data
and no Metadata record): the topic travels with the messages, in sqlite3 and MCAP alike.
mission_record() reads custom_data, else the topic, else the Metadata record.
"""

from __future__ import annotations

import json
import platform

CONFIG_TOPIC = "/tether_deployer/config"
CONFIG_TYPE = "std_msgs/msg/String"
CONFIG_KEY = "tether_deployer/mission_config"
TIME_MODE_KEY = "tether_deployer/time_mode"
VERSIONS_KEY = "tether_deployer/versions"
MCAP_METADATA_NAME = "tether_deployer"
VERSIONED = ("tether_deployer", "rclpy", "rosbags", "mcap", "numpy", "scipy")


def software_versions(**extra: str) -> dict[str, str]:
    """The versions a recording was made with: Python, the packages (VERSIONED; 'unknown' for
    one not installed as a distribution) and extra (e.g. rmw)."""
    from importlib import metadata

    out = {"python": platform.python_version()}
    for name in VERSIONED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "unknown"
    out.update({k: str(v) for k, v in extra.items()})
    return out


def custom_data(config: dict, time_mode: str, versions: dict) -> dict[str, str]:
    """metadata.yaml's custom_data (and the MCAP Metadata record) of a recording."""
    return {CONFIG_KEY: json.dumps(config), TIME_MODE_KEY: time_mode,
            VERSIONS_KEY: json.dumps(versions)}


def config_text(config: dict, time_mode: str, versions: dict) -> str:
    """The data of the CONFIG_TOPIC message."""
    return json.dumps({"mission_config": config, "time_mode": time_mode, "versions": versions},
                      sort_keys=True)


def _from_custom(custom: dict, where: str) -> dict | None:
    text = custom.get(CONFIG_KEY)
    if not text:
        return None
    try:
        config = json.loads(text)
        versions = json.loads(custom.get(VERSIONS_KEY) or "{}")
    except ValueError as exc:
        raise ValueError(f"bad mission configuration in {where}: {exc}") from None
    return {"config": config, "time_mode": custom.get(TIME_MODE_KEY, "lockstep"),
            "versions": versions, "source": where}


def _from_topic(text: str) -> dict:
    try:
        doc = json.loads(text)
        if not isinstance(doc, dict) or not isinstance(doc.get("mission_config"), dict):
            raise ValueError("not an object with mission_config")
    except ValueError as exc:
        raise ValueError(f"bad mission configuration on {CONFIG_TOPIC}: {exc}") from None
    return {"config": doc["mission_config"], "time_mode": doc.get("time_mode", "lockstep"),
            "versions": doc.get("versions") or {}, "source": CONFIG_TOPIC}


def mission_record(bag) -> dict:
    """{'config': dict, 'time_mode', 'versions', 'source'} of an open bag.Bag: from its
    custom_data, else its CONFIG_TOPIC message, else (MCAP) its Metadata record. ValueError
    naming the bag when none holds it."""
    def checked(read, *args):
        try:
            return read(*args)
        except ValueError as exc:
            raise ValueError(f"bag {bag.path}: {exc}") from None

    found = checked(_from_custom, bag.custom_data, "custom_data")
    if found is None and CONFIG_TOPIC in bag.topics:
        for _topic, _t, msg in bag.messages([CONFIG_TOPIC]):  # the first one
            found = checked(_from_topic, msg.data)
            break
    if found is None:
        found = checked(_from_custom, bag.mcap_metadata(MCAP_METADATA_NAME),
                        f"the MCAP Metadata record {MCAP_METADATA_NAME}")
    if found is None:
        raise ValueError(f"bag {bag.path}: no mission configuration (neither custom_data "
                         f"{CONFIG_KEY} nor a {CONFIG_TOPIC} message); was it recorded by "
                         f"tether_deployer's recorder?")
    return found
