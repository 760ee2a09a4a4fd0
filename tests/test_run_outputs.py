"""aop.outputs.RunOutputs: a run's trace and summary are made at once, committed together, and
removed together when the run does not finish."""

from __future__ import annotations

import json

import pytest

from aop.outputs import RunOutputs


def test_both_files_appear_only_on_commit(tmp_path):
    trace, summary = tmp_path / "t.jsonl", tmp_path / "s.json"
    with RunOutputs(trace, summary) as outputs:
        outputs.trace_stream.write(b'{"kind":"x"}\n')
        assert sorted(p.name.split(".")[1] for p in tmp_path.iterdir()) == ["s", "t"]   # temporaries
        assert not trace.exists() and not summary.exists()
        outputs.commit({"b": 1, "a": 2})
    assert trace.read_bytes() == b'{"kind":"x"}\n'
    assert summary.read_text() == '{\n  "b": 1,\n  "a": 2\n}\n'          # its own key order
    assert json.loads(summary.read_text()) == {"a": 2, "b": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json", "t.jsonl"]


def test_a_failure_inside_the_block_leaves_nothing_and_keeps_older_files(tmp_path):
    trace = tmp_path / "t.jsonl"
    trace.write_text("older\n")
    with pytest.raises(KeyboardInterrupt):
        with RunOutputs(trace, tmp_path / "s.json") as outputs:
            outputs.trace_stream.write(b"partial\n")
            raise KeyboardInterrupt
    assert [p.name for p in tmp_path.iterdir()] == ["t.jsonl"] and trace.read_text() == "older\n"


def test_an_unwritable_summary_fails_at_once_and_removes_the_trace_temporary(tmp_path):
    with pytest.raises(OSError) as caught:
        RunOutputs(tmp_path / "t.jsonl", tmp_path / "missing" / "s.json")
    assert caught.value.filename == str(tmp_path / "missing" / "s.json")
    assert list(tmp_path.iterdir()) == []


def test_no_paths_no_files(tmp_path):
    with RunOutputs() as outputs:
        assert outputs.trace_stream is None
        outputs.commit({"a": 1})
    assert list(tmp_path.iterdir()) == []
