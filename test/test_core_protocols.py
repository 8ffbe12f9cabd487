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

"""Protocol tables: lookup, validation that names row and field, YAML round trip."""

import math

from pendulum_ros.core.errors import TableError
from pendulum_ros.core.files import OutputError
from pendulum_ros.core.protocols import (
    load_table,
    make_table,
    Protocol,
    save_table,
    table_from_dict,
    table_to_yaml,
)
from pendulum_ros.paths import default_table_file
import pytest
import yaml

TABLE = make_table([(0.0, 1.8, 0.0, 0.0), (1.8, 3.0, 0.4, 0.2), (3.5, 5.0, 0.3, 0.4)])


def test_lookup_uses_the_speed_magnitude_half_open_rows_and_an_inclusive_last_edge():
    assert TABLE.lookup(1.0) == TABLE.lookup(-1.0) == 0
    assert TABLE.lookup(1.8) == 1 and TABLE.lookup(-2.99) == 1
    assert TABLE.lookup(5.0) == 2
    assert TABLE.lookup(3.2) is None  # a gap between rows is uncovered
    assert TABLE.lookup(5.01) is None


def _document(**row_changes):
    rows = [
        {'name': 'U0', 'v_min': 0.0, 'v_max': 1.8, 't1': 0.0, 'tau': 0.0},
        {'name': 'U1', 'v_min': 1.8, 'v_max': 3.0, 't1': 0.4, 'tau': 0.2},
    ]
    rows[1].update(row_changes)
    return {'format': 'pendulum_ros/protocol_table/1', 'source': 'test', 'protocols': rows}


@pytest.mark.parametrize(
    'change, expected',
    [
        ({'tau': -0.1}, r"row 1 \('U1'\): 'tau' = -0.1 s must be >= 0"),
        ({'t1': math.nan}, r"row 1 \('U1'\): 't1' must be a finite number"),
        ({'v_min': 1.5}, r"row 1 \('U1'\): overlaps row 0"),
        ({'v_min': -1.0, 'v_max': 0.5}, r"row 1 \('U1'\): 'v_min' = -1 rad/s must be >= 0"),
        ({'v_max': 1.8}, r"row 1 \('U1'\): 'v_max' = 1.8 must exceed 'v_min'"),
        ({'t1': 9.0, 'tau': 2.0}, r"row 1 \('U1'\): t1 \+ tau = 11 s exceeds"),
        ({'v_max': 80.0}, r"row 1 \('U1'\): 'v_max' = 80 rad/s exceeds"),
        ({'name': 'U0'}, r'unique; repeated: U0'),
        ({'tau': 'long'}, r"'tau' must be a finite number"),
    ],
)
def test_a_bad_row_is_refused_naming_the_row_and_field(change, expected):
    with pytest.raises(TableError, match=expected):
        table_from_dict(_document(**change))


def test_unsorted_rows_are_refused():
    document = _document()
    document['protocols'].reverse()
    with pytest.raises(TableError, match='sorted by v_min'):
        table_from_dict(document)


def test_unknown_or_missing_keys_are_refused():
    document = _document()
    document['protocols'][1]['duration'] = 0.2
    with pytest.raises(TableError, match=r"row 1: unknown key\(s\) 'duration'"):
        table_from_dict(document)
    document = _document()
    del document['protocols'][0]['t1']
    with pytest.raises(TableError, match=r"row 0: missing key\(s\) 't1'"):
        table_from_dict(document)
    with pytest.raises(TableError, match='unknown key'):
        table_from_dict({**_document(), 'protocol': []})
    with pytest.raises(TableError, match="'format'"):
        table_from_dict({**_document(), 'format': 'other/2'})


def test_a_table_survives_a_yaml_round_trip_exactly(tmp_path):
    path = tmp_path / 't.yaml'
    table = make_table(
        [(0.0, 1.8, 0.0, 0.0), (1.8, 2.9125, 0.0400000001, 0.24)], source="it's: a test"
    )
    save_table(table, path)
    assert load_table(path) == table
    assert yaml.safe_load(table_to_yaml(table))['protocols'][1]['t1'] == 0.0400000001


def test_a_save_that_fails_midway_leaves_the_existing_file_untouched(tmp_path, monkeypatch):
    path = tmp_path / 't.yaml'
    save_table(TABLE, path)
    before = path.read_text()

    def disk_full(fd):
        raise OSError(28, 'No space left on device')

    monkeypatch.setattr('pendulum_ros.core.files.os.fsync', disk_full)
    with pytest.raises(OutputError, match=r't\.yaml: cannot write: No space left on device'):
        save_table(make_table([(0.0, 1.0, 0.0, 0.0)]), path)
    assert path.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ['t.yaml']  # no temporary left behind


def test_unreadable_and_malformed_files_give_one_clear_error(tmp_path):
    with pytest.raises(TableError, match='cannot read protocol table'):
        load_table(tmp_path / 'none.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('protocols: [\n')
    with pytest.raises(TableError, match=r'bad.yaml:\d+:\d+: not valid YAML') as caught:
        load_table(bad)
    assert '\n' not in str(caught.value)
    bad.write_text('- 1\n- 2\n')
    with pytest.raises(TableError, match='expected a mapping'):
        load_table(bad)


def test_the_shipped_table_is_valid_and_says_where_it_came_from():
    table = load_table(default_table_file())
    assert len(table) >= 2 and table.source
    assert table.protocols[0] == Protocol('U0', 0.0, table.protocols[0].v_max, 0.0, 0.0)
    assert table.coverage[0] == 0.0 and table.coverage[1] >= 5.0
