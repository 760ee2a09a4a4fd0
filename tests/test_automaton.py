"""The Fig. 7 automaton: its table and the derivation of input symbols."""

import pytest

from aop.agents import automaton as a

Q0, Q1, Q2, Q3 = a.STATES


def test_the_five_tuple():
    assert a.FIG7.states == ("q0", "q1", "q2", "q3")
    assert a.FIG7.alphabet == (1, 2, 3, 4, 5)
    assert a.FIG7.initial == Q0 and a.FIG7.final == frozenset({Q0})
    assert len(a.TRANSITIONS) == 20


@pytest.mark.parametrize("state, symbol, target", [
    (Q0, 1, Q1), (Q0, 5, Q3), (Q0, 2, Q0), (Q0, 3, Q0), (Q0, 4, Q0),
    (Q1, 1, Q1), (Q1, 2, Q2), (Q1, 3, Q3), (Q1, 5, Q3), (Q1, 4, Q0),
    (Q2, 2, Q2), (Q2, 1, Q2), (Q2, 3, Q3), (Q2, 5, Q3), (Q2, 4, Q0),
    (Q3, 4, Q0), (Q3, 5, Q3), (Q3, 1, Q3), (Q3, 2, Q3), (Q3, 3, Q3),
])
def test_paper_transitions(state, symbol, target):
    assert a.FIG7.step(state, symbol) == target


def test_no_input_keeps_the_state_and_a_typical_episode_is_accepted():
    assert all(a.FIG7.step(q, a.NO_INPUT) == q for q in a.STATES)
    assert a.FIG7.run([1, 1, 2, 0, 3, 5, 4]) == [Q0, Q1, Q1, Q2, Q2, Q3, Q3, Q0]
    assert a.FIG7.accepts([5, 4]) and not a.FIG7.accepts([1, 2])


def test_attention_is_kept_while_far_obstacles_are_seen():
    """q2 takes "the same course of actions followed at the survey state", where input 1 keeps the
    state: a far obstacle seen again after the survey found free space (the forward beam back at
    90° sees the same hill) does not reopen the survey; only 3 and 5 (danger) or 4 (passed) end it."""
    assert a.FIG7.run([1, 2, 1, 1, 2, 1]) == [Q0, Q1, Q2, Q2, Q2, Q2, Q2]
    assert a.FIG7.run([1, 2, 1, 3]) == [Q0, Q1, Q2, Q2, Q3]


def test_a_partial_table_is_rejected():
    table = dict(a.TRANSITIONS)
    del table[(Q2, 4)]
    with pytest.raises(ValueError):
        a.Automaton(a.STATES, a.ALPHABET, table, Q0, frozenset({Q0}))


def sym(state, **kw):
    base = dict(forward_range=50.0, forward_echo=False)
    base.update(kw)
    return a.input_symbol(state, a.Percepts(**base), survey_range=40.0, collision_range=25.0)


def test_input_derivation_in_terrain_following():
    assert sym(Q0) == a.NO_INPUT
    assert sym(Q0, forward_range=30.0, forward_echo=True) == 1
    assert sym(Q0, forward_range=20.0, forward_echo=True) == 5
    assert sym(Q0, forward_range=45.0, forward_echo=True) == a.NO_INPUT        # beyond the survey limit
    assert sym(Q0, forward_range=20.0, forward_echo=False) == a.NO_INPUT


def test_input_derivation_with_a_reference():
    ref = dict(reference_distance=40.0)
    assert sym(Q1, mapper_free=True, forward_range=30.0, forward_echo=True, **ref) == 2
    assert sym(Q1, mapper_free=False, **ref) == 2                              # no more detections
    assert sym(Q1, mapper_free=False, forward_range=30.0, forward_echo=True, **ref) == 1
    assert sym(Q1, mapper_free=True, reference_distance=10.0) == 3
    assert sym(Q3, passed_reference=True, reference_distance=5.0) == 4
    # Danger first: an obstacle within the limit beats a report and passing.
    assert sym(Q2, forward_range=10.0, forward_echo=True, passed_reference=True, mapper_free=True, **ref) == 5


def test_a_steered_beam_reports_no_forward_detections():
    ref = dict(reference_distance=40.0, forward_looking=False)
    assert sym(Q1, mapper_free=False, forward_range=10.0, forward_echo=True, **ref) == a.NO_INPUT
    assert sym(Q1, mapper_free=True, **ref) == 2
