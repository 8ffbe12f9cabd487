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
A node process's life: rclpy up, the node built and spun, a clean end on SIGINT/SIGTERM.

Two ways to stop. By default rclpy's own handlers turn SIGINT/SIGTERM into a
shutdown of the context, at any point of the node's work. With its own signal
handling (:func:`install_stop_handlers`) a signal only sets
:func:`stop_requested`; the loop of the node looks at it and returns, and the
context stays up until the node is destroyed. Then the node can still let its
readers acknowledge its last messages (:func:`wait_for_acks`), which is
impossible once rclpy has shut down, and no publish or wait of the node ever
meets a context shut down under it.

A node process ends with its parent (:func:`end_with_parent`): when the process
that started it dies, even by SIGKILL, the kernel sends it SIGTERM, which stops it
as above (``PENDULUM_ROS_OUTLIVE_PARENT=1`` turns that off, e.g. for ``nohup``).
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import tempfile
import time
from typing import Callable, Iterable, Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import InvalidHandle, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from .rclpy_adapter import RCLError
from ..core.errors import ParameterError, PendulumError
from ..core.yaml_files import load_yaml_file
from ..paths import use_fastdds_profile

FLUSH_BUDGET = 3.5  # s (wall) for all of a node's publishers together, see wait_for_acks
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)

OUTLIVE_PARENT_VARIABLE = 'PENDULUM_ROS_OUTLIVE_PARENT'
_PR_SET_PDEATHSIG = 1  # linux/prctl.h
_PARENT = os.getppid()  # the parent at import, before any chance to have lost it

_stop_signals: list[int] = []


def _note_stop_signal(number: int, _frame) -> None:
    _stop_signals.append(number)


def install_stop_handlers() -> None:
    """Make SIGINT and SIGTERM set :func:`stop_requested` instead of stopping the process."""
    for number in STOP_SIGNALS:
        signal.signal(number, _note_stop_signal)


def request_stop(number: int = signal.SIGTERM) -> None:
    """Stop the process's loop as a SIGTERM would (with :func:`install_stop_handlers`)."""
    _stop_signals.append(number)


def stop_requested() -> bool:
    """Return True once a SIGINT or SIGTERM arrived (with :func:`install_stop_handlers`)."""
    return bool(_stop_signals)


def end_with_parent() -> None:
    """
    Have the kernel send this process SIGTERM when its parent dies (Linux ``prctl``).

    A script killed with SIGKILL cannot stop its children; this way they stop
    themselves, cleanly (SIGTERM is a stop signal to every node). If the parent is
    gone already, the SIGTERM is sent at once. Off with ``PENDULUM_ROS_OUTLIVE_PARENT=1``.
    """
    if os.environ.get(OUTLIVE_PARENT_VARIABLE) == '1' or not sys.platform.startswith('linux'):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        return
    if os.getppid() != _PARENT:  # died before the prctl: nobody will send it
        os.kill(os.getpid(), signal.SIGTERM)


def quiet_rclpy_init(**options) -> None:
    """
    Run ``rclpy.init`` with rcl's own error lines held back; re-raise its RCLError.

    rcl logs "Failed to parse global arguments" on stderr before it raises; the
    caller says the same in its one line (:func:`rcl_error_line`). What rcl writes
    on a successful start is passed on unchanged.
    """
    sys.stderr.flush()
    saved = os.dup(2)
    failed = False
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            rclpy.init(**options)
        except RCLError:
            failed = True
            raise
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            if not failed:
                held.seek(0)
                text = held.read()
                if text:
                    sys.stderr.buffer.write(text)
                    sys.stderr.flush()


def init_rclpy(own_signals: bool, args: Sequence[str] | None = None) -> None:
    """
    Initialise rclpy with the package's Fast DDS profile (config/fastdds.xml) by default.

    ``own_signals``: the process handles SIGINT/SIGTERM itself; the handlers are
    installed first, so a signal during ``rclpy.init`` is kept too.
    """
    if own_signals:
        install_stop_handlers()
    use_fastdds_profile()
    if own_signals:
        quiet_rclpy_init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    else:
        quiet_rclpy_init(args=args)


def wait_for_acks(publishers: Iterable, budget: float = FLUSH_BUDGET) -> float:
    """
    Wait until every reader has acknowledged what ``publishers`` sent; return the s waited.

    A reliable writer that goes away takes its unacknowledged samples with it, so a
    recorder could miss the last messages of a run. Readers acknowledge in answer to
    the writer's heartbeat: every 0.1 s with config/fastdds.xml, every 3 s with Fast
    DDS's defaults. The heartbeats of the publishers run concurrently, hence one
    ``budget`` (s, wall) for all. Stops early, without error, once the context is gone.
    """
    start = time.monotonic()
    for publisher in publishers:
        left = budget - (time.monotonic() - start)
        if left <= 0:
            break
        try:
            if not publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                break
        except (InvalidHandle, RCLError):
            break
    return time.monotonic() - start


def check_params_files(args: Sequence[str]) -> None:
    """
    Refuse a ``--params-file`` that our YAML loader refuses (ParameterError), before rcl.

    rcl's parser takes minutes over a deeply nested file and reads any size; ours
    refuses size, depth, aliases, duplicate keys and bad bytes at once, in one line.
    """
    for flag, path in zip(args, args[1:]):
        if flag == '--params-file':
            load_yaml_file(path, ParameterError, 'parameters file')


def rcl_error_line(error: Exception) -> str:
    """Return an rcl error as one line, without rcl's source locations (``, at /...``)."""
    text = ' '.join(str(error).split())
    text = text.split(', at /', 1)[0].rstrip()
    # rcl's reason for an override it cannot read at all, e.g. '-p duration:=' (empty)
    return text.replace('. Error: error not set', ': no value, or not a YAML value')


def run_node(
    factory: Callable[[], Node],
    spin: Callable[[Node], None] | None = None,
    finish: Callable[[Node], None] | None = None,
    own_signals: bool | None = None,
    *,
    program: str,
) -> int:
    """
    Run one node process; return its exit status.

    Initialise rclpy (:func:`init_rclpy`), make the node, spin it (``rclpy.spin``
    or ``spin(node)``), then ``finish(node)``; always destroy it; no traceback on
    Ctrl-C. A bad start-up value (an error of ours, a refused parameter, an output
    that exists already, arguments rcl cannot parse) is one line
    ``<program>: error: ...`` on stderr and exit status 2. ``program``: the
    executable's name (setup.py's console script), the same whether the node runs
    as ``ros2 run pendulum_ros <program>`` or ``python -m``.

    With ``own_signals`` (implied by a ``finish``) ``spin`` must return or raise
    ``ExternalShutdownException`` soon after :func:`stop_requested` (the
    participants' loops look every 10 ms, the plant's at least every 0.1 s of
    waiting), so that ``finish`` still has a live context.
    """
    if own_signals is None:
        own_signals = finish is not None
    try:
        check_params_files(sys.argv)
        init_rclpy(own_signals, sys.argv)
    except PendulumError as error:
        print(f'{program}: error: {error}', file=sys.stderr)
        return 2
    except RCLError as error:  # rcl's own lines were held back: this one says it
        print(f'{program}: error: {rcl_error_line(error)}', file=sys.stderr)
        return 2
    end_with_parent()  # after init: a SIGTERM sent at once meets the stop handlers
    node = None
    try:
        node = factory()
        (spin or rclpy.spin)(node)
        if finish is not None:
            finish(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (PendulumError, ParameterException, FileExistsError) as error:
        hint = '' if "'INTEGER', expecting type 'DOUBLE'" not in str(error) else (
            ' (a float parameter: write it with a decimal point, 1.0; ROS reads 1 as an integer)'
        )
        print(f'{program}: error: {error}{hint}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
