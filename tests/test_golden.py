"""The golden-trace comparison: reading, field differences, the readable failure text, the store."""

from __future__ import annotations

import json

import pytest

from aop.runtime import Trace
from aop.testing.golden import (MISSING, GoldenFileError, GoldenMismatch, GoldenStore, describe_mismatch,
                                events_of, field_differences, first_differences, read_events, to_jsonl_bytes)


def _events(n: int = 8) -> list[dict]:
    return [{"t": 0.1 * i, "seq": i, "kind": "sample" if i % 2 else "send",
             "x": float(i), "msg": {"to": "pilot", "content": ["ping", {"ranges": [1.0, 2.0 + i]}]}}
            for i in range(n)]


def test_field_differences_name_the_nested_leaf_and_missing_keys():
    a = {"x": 1.0, "msg": {"content": ["ping", {"ranges": [1.0, 2.0]}]}, "gone": 1}
    b = {"x": 1.0, "msg": {"content": ["ping", {"ranges": [1.0, 2.5]}]}, "new": True}
    diffs = {(d.path, d.expected, d.actual) for d in field_differences(a, b)}
    assert diffs == {("msg.content[1].ranges[1]", 2.0, 2.5), ("gone", 1, MISSING), ("new", MISSING, True)}


def test_field_differences_are_exact_by_default_and_tolerant_on_request():
    assert field_differences({"x": 1.0}, {"x": 1.0 + 1e-12}) != []
    assert field_differences({"x": 1.0}, {"x": 1.0 + 1e-12}, abs_tol=1e-9) == []
    assert field_differences({"x": True}, {"x": 1}, abs_tol=1.0) != []    # a bool is not a number


def test_first_differences_reports_positions_and_a_shorter_trace():
    expected = _events(6)
    actual = [dict(e) for e in expected[:5]]
    actual[2]["x"] = 99.0
    diffs = first_differences(expected, actual)
    assert [d.index for d in diffs] == [2, 5]
    assert [f.path for f in diffs[0].fields] == ["x"]
    assert diffs[1].actual is None and diffs[1].expected == expected[5]


def test_mismatch_text_shows_event_number_time_kind_fields_and_context():
    expected = _events()
    actual = [json.loads(json.dumps(e)) for e in expected]
    actual[5]["x"] = 7.5
    actual[5]["msg"]["content"][1]["ranges"][1] = 0.25
    text = describe_mismatch("demo", expected, actual, context=2)
    assert "first difference at event #5" in text
    assert "expected #5 t=0.500000 sample" in text and "recorded #5 t=0.500000 sample" in text
    assert "x: expected 5.0, recorded 7.5" in text
    assert "msg.content[1].ranges[1]: expected 7.0, recorded 0.25" in text
    assert "    #3 t=0.300000 sample" in text and "    #4 t=0.400000 send" in text   # context before
    assert "    #2 " not in text
    assert "--update-golden" in text


def test_mismatch_text_shows_a_field_present_on_one_side_only():
    expected = _events(3)
    actual = [dict(e) for e in expected]
    actual[1]["extra"] = [1, 2]
    del actual[1]["x"]
    text = describe_mismatch("demo", expected, actual)
    assert "extra: expected <missing>, recorded [1,2]" in text
    assert "x: expected 1.0, recorded <missing>" in text


def test_equal_traces_have_no_mismatch():
    assert describe_mismatch("same", _events(), _events()) is None


def test_events_of_a_trace_equal_those_of_its_file(tmp_path):
    trace = Trace()
    trace.emit("belief", agent="a", fact=("at", 1), value=2.5)
    trace.emit("send", msg={"to": "b"})
    path = tmp_path / "t.jsonl"
    trace.write_jsonl(str(path))
    assert events_of(trace) == read_events(path) == events_of(trace.to_jsonl_bytes())
    assert to_jsonl_bytes(events_of(trace)) == trace.to_jsonl_bytes()


def test_a_bad_golden_file_is_located(tmp_path):
    path = tmp_path / "bad.jsonl"
    path.write_text('{"t": 0, "kind": "x"}\nnot json\n')
    with pytest.raises(GoldenFileError, match=r"bad.jsonl:2: not a JSON line"):
        read_events(path)
    path.write_text('[1, 2]\n')
    with pytest.raises(GoldenFileError, match=r"bad.jsonl:1: a trace line must be a JSON object"):
        read_events(path)


def test_store_creates_only_when_updating_then_compares(tmp_path):
    store = GoldenStore(tmp_path)
    with pytest.raises(GoldenMismatch, match="no golden trace 'run'"):
        store.check("run", _events())
    updating = GoldenStore(tmp_path, update=True)
    updating.check("run", _events())
    assert updating.written == [tmp_path / "run.jsonl"]
    assert (tmp_path / "run.jsonl").read_bytes() == to_jsonl_bytes(_events())
    store.check("run", _events())                         # equal: passes
    changed = _events()
    changed[3]["x"] = -1.0
    with pytest.raises(GoldenMismatch, match=r"first difference at event #3"):
        store.check("run", changed)
    again = GoldenStore(tmp_path, update=True)
    again.check("run", _events())                         # unchanged: nothing rewritten
    assert again.written == []
    assert [p.name for p in tmp_path.iterdir()] == ["run.jsonl"]   # no temporary left behind


def test_golden_names_are_plain_file_names(tmp_path):
    with pytest.raises(ValueError, match="plain file name"):
        GoldenStore(tmp_path).path("../escape")
