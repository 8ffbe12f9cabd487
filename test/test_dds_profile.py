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
The Fast DDS profile every pendulum_ros process loads, and how a participant stops.

config/fastdds.xml shortens the reliable writers' heartbeat (repairs and the acks
before exit take 0.1 s instead of 3 s), the participant lease (2 s) and keeps every
transport on loopback. Fast DDS reports a profile it cannot parse
and carries on with its defaults, so a typo in the file would only make things
slow; these tests catch that, and that the variable named is the one Fast DDS reads.
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from graph_harness import start, stop
from pendulum_ros.paths import fastdds_profile_file, FASTDDS_PROFILE_VARIABLE

PROBE = """
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('profile_probe')
node.create_publisher(String, '/profile_probe', 10)
node.destroy_node()
rclpy.shutdown()
print('participant made')
"""


def participant_output(env: dict, profile) -> str:
    done = subprocess.run(
        [sys.executable, '-c', PROBE],
        env={**env, FASTDDS_PROFILE_VARIABLE: str(profile)},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert 'participant made' in done.stdout
    return done.stdout + done.stderr


def test_fast_dds_loads_the_shipped_profile_without_a_parse_error(ros_env, tmp_path):
    shipped = fastdds_profile_file()
    assert 'XMLPARSER' not in participant_output(ros_env, shipped)
    # The same variable with a broken copy: Fast DDS does read it, and says so.
    broken = tmp_path / 'broken.xml'
    broken.write_text(shipped.read_text().replace('<sec>0</sec>', '<sec>zero</sec>'))
    output = participant_output(ros_env, broken)
    assert 'XMLPARSER' in output and 'heartbeatPeriod' in output


def test_a_node_sets_the_profile_unless_the_caller_chose_one(monkeypatch, tmp_path):
    from pendulum_ros.paths import use_fastdds_profile

    monkeypatch.delenv(FASTDDS_PROFILE_VARIABLE, raising=False)
    use_fastdds_profile()
    assert os.environ[FASTDDS_PROFILE_VARIABLE] == str(fastdds_profile_file())
    own = tmp_path / 'mine.xml'
    monkeypatch.setenv(FASTDDS_PROFILE_VARIABLE, str(own))
    use_fastdds_profile()
    assert os.environ[FASTDDS_PROFILE_VARIABLE] == str(own)


def test_a_controller_stopped_by_sigterm_or_sigint_exits_cleanly_while_it_waits_for_recorders(
    ros_env, tmp_path
):
    """
    Stop a controller that waits for its recorders promptly and cleanly by a signal.

    Controllers take SIGINT/SIGTERM themselves (to flush what their recorders have not
    acknowledged): a signal must still end one promptly, with exit code 0, while it waits
    for its start (the graph tests stop running ones the same way, and check their codes).
    """
    for number in (signal.SIGTERM, signal.SIGINT):
        feedback = start('feedback', ros_env, tmp_path, use_sim_time=True, wait_for_recorders=1)
        deadline = time.monotonic() + 30
        log = tmp_path / 'feedback.log'
        while 'feedback K' not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert 'feedback K' in log.read_text(), log.read_text()
        assert stop(feedback, number, timeout=10.0) == 0, log.read_text()
        assert 'Traceback' not in log.read_text()


def udp_addresses(pid: int) -> set[str]:
    """Return the local IPv4/IPv6 addresses of every UDP socket of process ``pid`` (Linux)."""
    inodes = set()
    for fd in Path(f'/proc/{pid}/fd').iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith('socket:['):
            inodes.add(target[8:-1])
    addresses = set()
    for table, width in (('udp', 8), ('udp6', 32)):
        for line in Path(f'/proc/{pid}/net/{table}').read_text().splitlines()[1:]:
            fields = line.split()
            if fields[9] in inodes:
                hex_address = fields[1].split(':')[0]
                if width == 8:  # little-endian IPv4
                    addresses.add(
                        '.'.join(str(int(hex_address[i:i + 2], 16)) for i in (6, 4, 2, 0))
                    )
                else:
                    addresses.add('ipv6:' + hex_address)
    return addresses


def node_sockets(env: dict, tmp_path: Path, profile: str | None) -> set[str]:
    """Start a feedback node as a plain `ros2 run` would (no env.sh) and list its UDP binds."""
    env = {k: v for k, v in env.items() if k not in ('ROS_AUTOMATIC_DISCOVERY_RANGE',)}
    env.pop(FASTDDS_PROFILE_VARIABLE, None)
    if profile is not None:
        env[FASTDDS_PROFILE_VARIABLE] = profile
    tmp_path.mkdir(parents=True, exist_ok=True)
    feedback = start('feedback', env, tmp_path)
    try:
        deadline = time.monotonic() + 30
        log = tmp_path / 'feedback.log'
        while 'feedback K' not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.05)
        return udp_addresses(feedback.pid)
    finally:
        stop(feedback)


def test_a_node_started_without_env_sh_binds_loopback_only(ros_env, tmp_path):
    """
    Keep a node's sockets on 127.0.0.1 without env.sh's localhost discovery.

    The node points Fast DDS at config/fastdds.xml itself (shared memory and UDPv4 on
    127.0.0.1 only): no socket on another interface or on all of them (0.0.0.0); the
    multicast discovery group, if any, is joined on loopback. The shipped network
    profile, the documented opt-out, does bind all interfaces: the check can fail.
    """
    mine = node_sockets(ros_env, tmp_path / 'shipped', None)
    assert mine, 'no UDP socket found'
    unicast = {a for a in mine if not 224 <= int(a.split('.')[0]) <= 239}
    assert unicast == {'127.0.0.1'}, mine
    network = node_sockets(
        ros_env, tmp_path / 'network', str(fastdds_profile_file().with_name('fastdds_network.xml'))
    )
    assert '0.0.0.0' in network or any(a not in ('127.0.0.1',) for a in network), network


def test_env_sh_picks_a_domain_no_participant_on_this_host_uses():
    """
    Pick the ROS domain in env.sh: the first one whose RTPS ports are free on this host.

    Domain d's participants bind UDP ports 7400 + 250 d ... + 249. With a port of every
    domain but one bound, env.sh must pick that one; a caller's choice is kept.
    """
    import socket

    root = Path(__file__).resolve().parent.parent
    busy = set()  # domains with a UDP port bound now (another test run, another agent)
    for table in ('/proc/net/udp', '/proc/net/udp6'):
        for line in Path(table).read_text().splitlines()[1:]:
            port = int(line.split()[1].split(':')[1], 16)
            busy.add((port - 7400) // 250 if port >= 7400 else None)
    free = next(d for d in range(42, 102) if d not in busy)  # the one left free
    held = []
    try:
        for domain in range(1, 102):
            if domain == free:
                continue
            held.append(socket.socket(socket.AF_INET, socket.SOCK_DGRAM))
            try:
                held[-1].bind(('127.0.0.1', 7400 + 250 * domain + 249))
            except OSError:
                pass  # bound by somebody else already: in use all the same
        env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
        script = f'set -euo pipefail; source {root}/scripts/env.sh; echo "$ROS_DOMAIN_ID"'
        picked = subprocess.run(
            ['bash', '-c', script], env=env, capture_output=True, text=True, timeout=60
        )
        kept = subprocess.run(
            ['bash', '-c', script],
            env={**env, 'ROS_DOMAIN_ID': '7'},
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        for sock in held:
            sock.close()
    assert picked.stdout.strip() == str(free), picked.stdout + picked.stderr
    assert kept.stdout.strip() == '7'
