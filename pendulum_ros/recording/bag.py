# Copyright 2026 pendulum_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
A run on disk: a rosbag2 bag folder ``<name>/`` holding ``<name>_0.mcap`` and ``metadata.yaml``.

That is exactly what ``ros2 bag record -s mcap`` leaves, so ``ros2 bag info``,
``ros2 bag play`` and every MCAP tool take the folder or the file. The
``metadata.yaml`` (rosbag2 metadata version 9) is written when the run is
closed; a killed recorder leaves the folder without it, and then the ``.mcap``
file is the run (``ros2 bag reindex`` rebuilds the yaml; this project's reader
needs neither).

:class:`RunWriter` is the ROS-free half of the recorder: topics in, messages
(serialized CDR bytes) in, file out.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
import re

import yaml

from .mcap import ChunkPolicy, McapWriter
from .schema import message_definition, MessageDefinition
from ..core.files import atomic_write_text

METADATA_VERSION = 9  # rosbag2 Jazzy's BagMetadata version
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}  # rmw's "unspecified" duration


def default_run_name(now: datetime | None = None) -> str:
    """``run_YYYY_MM_DD-HH_MM_SS``, the shape of rosbag2's default bag names."""
    return (now or datetime.now()).strftime('run_%Y_%m_%d-%H_%M_%S')


@dataclass(frozen=True)
class OfferedQos:
    """A publisher's QoS as rosbag2 stores it (``ros2 bag play`` republishes with it)."""

    history: str = 'keep_last'
    depth: int = 100
    reliability: str = 'reliable'
    durability: str = 'volatile'

    def as_yaml_dict(self) -> dict:
        return {
            'history': self.history,
            'depth': self.depth,
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': INFINITE_DURATION,
            'lifespan': INFINITE_DURATION,
            'liveliness': 'automatic',
            'liveliness_lease_duration': INFINITE_DURATION,
            'avoid_ros_namespace_conventions': False,
        }


class _PlainDumper(yaml.SafeDumper):
    """No anchors/aliases: every reader of metadata.yaml sees plain values."""

    def ignore_aliases(self, data):
        return True


def _dump(data) -> str:
    return yaml.dump(data, Dumper=_PlainDumper, sort_keys=False)


def qos_yaml(profiles: list[OfferedQos]) -> str:
    """Return the ``offered_qos_profiles`` string of an MCAP channel (rosbag2 format 9)."""
    return _dump([p.as_yaml_dict() for p in profiles]).rstrip('\n')


@dataclass
class _Topic:
    name: str
    type_name: str
    channel_id: int
    qos: list[OfferedQos]
    type_hash: str
    count: int = 0


@dataclass
class RunWriter:
    """Write a run folder. ``add_topic`` before the topic's first ``write``."""

    folder: Path
    policy: ChunkPolicy = field(default_factory=ChunkPolicy)
    definitions: dict[str, MessageDefinition] = field(default_factory=dict)

    def __post_init__(self):
        self.folder = Path(self.folder)
        if self.folder.exists() and any(self.folder.iterdir()):
            raise FileExistsError(
                f'{self.folder} exists and is not empty; a run never overwrites another'
            )
        self.folder.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.folder / f'{self.folder.name}_0.mcap'
        self.writer = McapWriter(self.mcap_path, self.policy)
        self.topics: dict[str, _Topic] = {}
        self._schema_ids: dict[str, int] = {}
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self.closed = False

    def add_topic(self, topic: str, type_name: str, qos: list[OfferedQos] | None = None) -> None:
        if topic in self.topics:
            return
        if not re.match(r'^/[A-Za-z0-9_/~{}]*$', topic):
            raise ValueError(f'topic {topic!r} is not a fully qualified ROS topic name')
        definition = self.definitions.get(type_name) or message_definition(type_name)
        schema_id = self._schema_ids.get(definition.name)
        if schema_id is None:
            schema_id = self._schema_ids[definition.name] = self.writer.add_schema(
                definition.name, definition.encoding, definition.text.encode()
            )
        qos = qos or [OfferedQos()]
        metadata = {'offered_qos_profiles': qos_yaml(qos), 'topic_type_hash': definition.type_hash}
        channel_id = self.writer.add_channel(schema_id, topic, 'cdr', metadata)
        self.topics[topic] = _Topic(topic, definition.name, channel_id, qos, definition.type_hash)

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int) -> None:
        entry = self.topics[topic]
        entry.count += 1
        self.writer.add_message(
            entry.channel_id, log_time, publish_time, data, sequence=entry.count
        )
        if self.start_ns is None or log_time < self.start_ns:
            self.start_ns = log_time
        if self.end_ns is None or log_time > self.end_ns:
            self.end_ns = log_time

    def flush_if_old(self) -> None:
        self.writer.flush_if_old()

    @property
    def message_count(self) -> int:
        return self.writer.message_count

    def close(self, custom_data: dict[str, str] | None = None) -> None:
        """Finish the .mcap (summary, indexes) and write ``metadata.yaml``."""
        if self.closed:
            return
        self.closed = True
        self.writer.close()
        atomic_write_text(self.folder / 'metadata.yaml', self.metadata_yaml(custom_data or {}))

    def metadata_yaml(self, custom_data: dict[str, str]) -> str:
        start = self.start_ns or 0
        duration = (self.end_ns - start) if self.end_ns is not None else 0
        name = self.mcap_path.name
        info = {
            'version': METADATA_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': self.message_count,
            'topics_with_message_count': [
                {
                    'topic_metadata': {
                        'name': t.name,
                        'type': t.type_name,
                        'serialization_format': 'cdr',
                        'offered_qos_profiles': [q.as_yaml_dict() for q in t.qos],
                        'type_description_hash': t.type_hash,
                    },
                    'message_count': t.count,
                }
                for t in self.topics.values()
            ],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [name],
            'files': [
                {
                    'path': name,
                    'starting_time': {'nanoseconds_since_epoch': start},
                    'duration': {'nanoseconds': duration},
                    'message_count': self.message_count,
                }
            ],
            'custom_data': dict(custom_data),
            'ros_distro': 'jazzy',
        }
        return _dump({'rosbag2_bagfile_information': info})
