"""ROS 2 MCAP bags written and read without ROS: the recording format of vehicle_dcc.

A bag is a directory laid out as ``ros2 bag record -s mcap`` lays it out::

    out/run/            the bag
      run_0.mcap        MCAP, profile "ros2": schemas "ros2msg" with the complete dependency text,
      run_1.mcap        channels "cdr" with offered_qos_profiles / topic_type_hash metadata,
      metadata.yaml     zstd-compressed chunks, message indexes, summary, rosbag2 metadata record

A single ``.mcap`` file is accepted wherever a bag is read. The serialized CDR bytes are stored
exactly as received (raw subscriptions), so nothing here needs rclpy: schemas come from the
``share/<pkg>/msg/*.msg`` files of the ROS install that built the messages, decoding from
``mcap_ros2``. The ROS side (raw subscriptions, replay) lives in vehicle_dcc/ros/nodes/recording.py
and vehicle_dcc/ros/replay.py.

Robustness: a writer flushes every finished chunk to the operating system and finishes a chunk
at least every ``flush_interval_s``, so a hard kill loses at most the unfinished chunk;
:func:`recover` rewrites what a killed writer left behind into a clean file. A writer opened on an
existing bag adds the next file (``run_1.mcap`` ...), never overwrites.

The modules, bottom up: :mod:`.definitions` (message definitions, type hashes, QoS),
:mod:`.files` (which files make a bag, topic selection, run metadata), :mod:`.writer`,
:mod:`.reader`, :mod:`.record` (the run record rebuilt from a bag), :mod:`.recover`,
:mod:`.completeness` (does a bag hold every step that was published) and :mod:`.plant_state`
(the ``PlantState`` wire layout).
"""
from .definitions import (QosProfile, canonical_type_name, message_definition_text, qos_profiles_yaml, split_type_name,
                          type_description_hash)
from .files import TopicSelection, bag_files, bag_runs, load_run_config, run_metadata
from .reader import BagInfo, BagMessage, BagReader, bag_info, bag_namespace, bag_topic, read_bag, scenario_name
from .record import PLANT_STATE_TOPIC, PLANT_STATE_TYPE, record_from_bag
from .recover import RecoveryReport, recover
from .writer import BagWriter, write_metadata_yaml

__all__ = [
    "PLANT_STATE_TOPIC", "PLANT_STATE_TYPE", "record_from_bag",
    "BagInfo", "BagMessage", "BagReader", "BagWriter", "QosProfile", "RecoveryReport", "canonical_type_name", "TopicSelection", "bag_files",
    "bag_info", "bag_namespace", "bag_runs", "bag_topic", "scenario_name",
    "load_run_config", "message_definition_text", "qos_profiles_yaml", "read_bag", "recover", "run_metadata",
    "split_type_name", "type_description_hash", "write_metadata_yaml",
]
