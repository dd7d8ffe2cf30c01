"""Hostile YAML ends in a typed ConfigError, quickly, with a bounded message."""

import time

import pytest

from rtdic.errors import ConfigError
from rtdic.experiments import load_experiment
from tests.helpers import PAPER_CONTACT, ROBOTS

PAPER_CONTACT_TEXT = PAPER_CONTACT.read_text()


def _load(tmp_path, text=None, data=None):
    path = tmp_path / "exp.yaml"
    if data is not None:
        path.write_bytes(data)
    else:
        path.write_text(text)
    return load_experiment(path)


@pytest.mark.parametrize("data", [
    "name: caf\xe9\n".encode("latin-1"),
    PAPER_CONTACT_TEXT.encode("utf-16"),
    bytes(range(256)),
])
def test_text_that_is_not_utf8_is_a_config_error(tmp_path, data):
    """Latin-1, UTF-16 and binary files say they are not UTF-8."""
    with pytest.raises(ConfigError, match="not UTF-8 text"):
        _load(tmp_path, data=data)


def test_duplicate_keys_are_refused(tmp_path):
    """A key given twice is an error with its line (YAML would keep the last silently)."""
    with pytest.raises(ConfigError, match=r"key 'duration' given twice \(line \d+\)"):
        _load(tmp_path, PAPER_CONTACT_TEXT + "duration: 3.0\n")


def test_sexagesimal_is_not_a_number(tmp_path):
    """``1:30`` is a string (YAML 1.2), not 90 s (YAML 1.1)."""
    with pytest.raises(ConfigError, match="^duration: must be a number, got str '1:30'"):
        _load(tmp_path, PAPER_CONTACT_TEXT.replace("duration: 10.0", "duration: 1:30"))


def test_deep_nesting_and_alias_bombs_fail_fast(tmp_path):
    """10,000 nested levels and a billion-laughs alias bomb are refused in well under a second."""
    deep = "name: " + "[" * 10000 + "]" * 10000 + "\n"
    levels = zip("abcdefgh", "bcdefghi", strict=True)
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in levels)
    for text, message in ((deep, "nested deeper than"), (bomb, "aliases")):
        start = time.perf_counter()
        with pytest.raises(ConfigError, match=message) as info:
            _load(tmp_path, text)
        assert time.perf_counter() - start < 2.0
        assert len(str(info.value)) < 400


def test_messages_show_values_cut_short(tmp_path):
    """A huge value in a wrong place is shown cut to 80 characters, not whole."""
    with pytest.raises(ConfigError) as info:
        _load(tmp_path, PAPER_CONTACT_TEXT.replace("duration: 10.0",
                                                   "duration: " + "x" * 5_000_000))
    assert len(str(info.value)) < 300 and "..." in str(info.value)


def test_a_64_alias_bomb_gives_a_short_message_at_once(tmp_path):
    """Issue 20 item 4: 64 aliases (the limit) expanding to 8⁹ strings: a ≤ 2 kB message, fast."""
    levels = ["&a0 [lol, lol, lol, lol, lol, lol, lol, lol]"]
    levels += [f"&a{i} [" + ", ".join([f"*a{i - 1}"] * 8) + "]" for i in range(1, 9)]
    text = PAPER_CONTACT_TEXT.replace(
        "task: [x, y]", "task: [[" + ", ".join(levels) + "]]").replace(
        "urdf: ../robots", f"urdf: {ROBOTS}")
    assert text.count("*a") == 64
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=r"^robot.task: unknown task axis \[\['lol'") as e:
        _load(tmp_path, text)
    # the value alone, rendered whole, would be ~1 GB; a message shows at most 80 characters of
    # it (MAX_SHOWN), and building it must not walk the expansion (1 s: a load is ~0.1 s)
    assert len(str(e.value)) <= 2000
    assert time.perf_counter() - start < 1.0


def test_every_rtdic_error_message_is_at_most_2000_characters():
    """The base class cuts a message built from an unbounded value (a safety net)."""
    from rtdic.errors import MAX_MESSAGE, RtdicError

    text = str(RtdicError("x" * 10**6))
    assert len(text) == MAX_MESSAGE and text.endswith("... [1000000 characters, cut]")
    assert str(RtdicError("short")) == "short"
