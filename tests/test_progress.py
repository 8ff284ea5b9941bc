"""Progress without a terminal: one line every 10 s at most, with episodes, best, success, ETA."""

from __future__ import annotations

import io
import itertools
import sys
from pathlib import Path

from mp_gym import _progress
from mp_gym._progress import ProgressLine, format_duration

sys.path.insert(0, str(Path(__file__).resolve().parent))
from optimize.runs import toy_run


def test_lines_are_rate_limited_and_complete():
    now = iter([0.0, 1.0, 5.0, 10.5, 12.0, 21.0, 25.0])
    out = io.StringIO()
    line = ProgressLine("optimize", 1000, stream=out, clock=lambda: next(now))
    printed = [line.update(done, best=1.23456, success=0.5)
               for done in (0, 100, 200, 300, 400, 500)]
    assert printed == [False, False, True, False, True, False]
    text = out.getvalue().splitlines()
    # 200 episodes between the first update (t = 1 s) and t = 10.5 s: 800 more take 38 s
    assert text[0] == ("optimize: 200/1000 episodes (20 %), best 1.235, success 50 %, "
                       "ETA 38 s")
    assert text[1].startswith("optimize: 400/1000 episodes (40 %)")


def test_disabled_prints_nothing():
    out = io.StringIO()
    line = ProgressLine("x", 10, enabled=False, stream=out, clock=itertools.count(0, 100).__next__)
    assert not any(line.update(i) for i in range(5)) and out.getvalue() == ""


def test_format_duration():
    assert [format_duration(s) for s in (5, 75, 7260)] == ["5 s", "1 min 15 s", "2 h 1 min"]


def test_optimize_without_a_terminal_prints_progress_lines(monkeypatch, capsys):
    clock = itertools.count(0.0, 4.0)  # every reading 4 s later: a line every 3rd generation
    monkeypatch.setattr(_progress.time, "monotonic", lambda: next(clock))
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False, raising=False)
    toy_run(None, None, budget=640)
    lines = [x for x in capsys.readouterr().out.splitlines() if x.startswith("optimize: ")]
    assert 2 <= len(lines) <= 5
    assert all(" episodes (" in x and ", best " in x and ", success " in x for x in lines)
    assert "ETA" in lines[0]
