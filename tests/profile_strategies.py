"""Hypothesis strategies for the analyzer's records (Joint, Follower, Uncommandable, RobotProfile).

Kept apart from tests/strategies.py (the motion tests' file). Values are drawn the way
the records allow them: finite floats, lower < upper, default inside the limits, any text.
"""

from __future__ import annotations

from hypothesis import strategies as st

from crisp.profile import LIMIT_SOURCES, Follower, Joint, RobotProfile, Uncommandable

#: Finite floats of a sane magnitude (joint limits in rad or m; no overflow in half_range).
finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
#: Names as they appear in MJCF files, and free text (messages, sources, morphology).
names = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_0123456789#", min_size=1, max_size=24)
free_text = st.text(max_size=60)


@st.composite
def limits(draw) -> tuple[float, float, float]:
    """(lower, upper, default) with lower < upper and lower <= default <= upper."""
    a, b = draw(finite), draw(finite)
    if a == b:
        b = a + 1.0
    lower, upper = min(a, b), max(a, b)
    default = draw(st.floats(min_value=lower, max_value=upper, allow_nan=False))
    return lower, upper, default


@st.composite
def joints(draw, name: str | None = None) -> Joint:
    kind = draw(st.sampled_from(("hinge", "slide")))
    lower, upper, default = draw(limits())
    return Joint(
        name=name if name is not None else draw(names),
        kind=kind,
        unit="rad" if kind == "hinge" else "m",
        lower=lower,
        upper=upper,
        default=default,
        body=draw(names),
        chain=draw(st.lists(names, max_size=5).map(tuple)),
        actuator=draw(st.one_of(st.just(""), names)),
        group=draw(st.sampled_from(("left arm", "right arm", "head", "waist", "torso", "body"))),
        limit_source=draw(st.sampled_from(LIMIT_SOURCES)),
        axis=draw(st.tuples(finite, finite, finite)),
    )


followers = st.builds(Follower, name=names, leader=names, ratio=finite, offset=finite)
uncommandables = st.builds(
    Uncommandable, name=names, kind=st.sampled_from(("hinge", "slide", "ball")), reason=free_text
)


@st.composite
def profiles(draw) -> RobotProfile:
    joint_names = draw(st.lists(names, max_size=6, unique=True))
    floating = draw(st.booleans())
    return RobotProfile(
        robot=draw(free_text),
        source=draw(free_text),
        joints=[draw(joints(name=n)) for n in joint_names],
        followers=draw(st.lists(followers, max_size=3)),
        uncommandable=draw(st.lists(uncommandables, max_size=3)),
        floating_base=floating,
        base_body=draw(names),
        base_pose=draw(st.lists(finite, min_size=7, max_size=7)) if floating else (),
        keyframe=draw(st.one_of(st.just(""), names)),
        morphology=draw(free_text),
        warnings=draw(st.lists(free_text, max_size=3)),
    )
