"""A seeded mutation fuzz of the mission loader (issue 22): every mutated corpus file either
loads with positions the file holds, or is refused with a MissionError that names the file,
says what is wrong on one short line and gives a line that exists. Nothing else escapes
(lxml's ValueError, a RecursionError, a traceback)."""

from __future__ import annotations

import math
import random
import re
from pathlib import Path

import pytest

from gpsnav.link.missions import MissionError, load_mission

DATA = Path(__file__).parent / "data" / "missions"
SEEDS = sorted(p for p in [*DATA.iterdir(), *(DATA / "broken").iterdir()] if p.is_file())
SEEDS = [p for p in SEEDS if p.suffix not in (".md", ".png")]
MUTATIONS = 10000
"""Mutated files per run: about 4 s on one core of the team's machine."""
INSERTS = (b"<", b">", b"{", b"}", b"[", b"]", b",", b'"', b"\t", b"\n", b"-", b".", b"0",
           b"9", b"e", b"N", b"S", b"W", b"null", b"1e999", b"\xff", b"&lt;", b"\r")  # fmt: skip
NUMBER = re.compile(rb"\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|\.\d+")


def mutate(data: bytes, rng: random.Random) -> bytes:
    """One to three of: flip a bit, cut or repeat a line, change a digit, delete or insert."""
    out = bytearray(data)
    for _ in range(rng.randint(1, 3)):
        kind = rng.randrange(6)
        if not out:
            out += rng.choice(INSERTS)
        i = rng.randrange(len(out))
        if kind == 0:
            out[i] ^= 1 << rng.randrange(8)
        elif kind in (1, 2):
            lines = bytes(out).split(b"\n")
            k = rng.randrange(len(lines))
            lines[k : k + 1] = [] if kind == 1 else [lines[k]] * rng.randint(2, 4)
            out = bytearray(b"\n".join(lines))
        elif kind == 3:
            digits = [j for j, c in enumerate(out) if 48 <= c <= 57]
            if digits:
                out[rng.choice(digits)] = rng.randint(48, 57)
        elif kind == 4:
            del out[i : i + rng.randint(1, 8)]
        else:
            out[i:i] = rng.choice(INSERTS)
    return bytes(out)


def magnitudes(data: bytes) -> set[float]:
    """Every unsigned number written in the file, as a float."""
    out = set()
    for m in NUMBER.finditer(data):
        try:
            out.add(float(m.group()))
        except (ValueError, OverflowError):
            continue
    return out


@pytest.mark.timeout(60)
def test_mutated_mission_files_load_as_written_or_are_refused_with_file_and_line(
    tmp_path: Path,
) -> None:
    rng = random.Random(22)
    escaped: list[str] = []
    outcomes = {"loaded": 0, "refused": 0}
    for n in range(MUTATIONS):
        seed = SEEDS[n % len(SEEDS)]
        data = mutate(seed.read_bytes(), rng)
        path = tmp_path / f"m{n % 50}{seed.suffix}"
        path.write_bytes(data)
        route = rng.choice([None, None, "1", "2", "x"])
        kind = rng.choice(["auto", "auto", "route", "waypoints", "track"])
        try:
            mission = load_mission(path, route=route, gpx_points=kind)
        except MissionError as e:
            outcomes["refused"] += 1
            text = str(e)
            lines = data.count(b"\n") + data.count(b"\r") + 1
            if not (
                text.startswith(f"{path}")
                and "\n" not in text
                and len(text) < 600
                and e.reason
                and (e.line is None or 1 <= e.line <= lines)
            ):
                escaped.append(f"{seed.name} #{n}: {text[:300]!r} line {e.line}")
            continue
        except Exception as e:  # noqa: BLE001 - this is what the fuzz looks for
            escaped.append(f"{seed.name} #{n}: {type(e).__name__}: {str(e)[:200]}")
            continue
        outcomes["loaded"] += 1
        written = magnitudes(data)
        for w in (*mission.waypoints, *([mission.home] if mission.home else [])):
            for value in (w.lat_deg, w.lon_deg):
                if not (math.isfinite(value) and abs(value) in written):
                    escaped.append(f"{seed.name} #{n}: {value!r} is not written in the file")
    assert escaped == []
    assert min(outcomes.values()) > MUTATIONS // 10, outcomes  # both ways, many times


# --- what the fuzz found, kept as plain tests ---------------------------------------------


def test_text_after_a_closing_quote_is_refused_not_joined_to_the_number(tmp_path: Path) -> None:
    f = tmp_path / "m.csv"
    f.write_text('lat,lon\n"15.5509","32.5824"9\n')  # csv's lenient reader made it 32.58249
    with pytest.raises(MissionError) as caught:
        load_mission(f)
    assert (caught.value.line, caught.value.reason) == (2, "CSV: ',' expected after '\"'")


def test_a_gpx_route_without_points_is_refused_by_name(tmp_path: Path) -> None:
    f = tmp_path / "m.gpx"
    f.write_text('<gpx version="1.1" creator="t"><rte><name>empty</name></rte></gpx>')
    with pytest.raises(MissionError, match="no route .rtept., waypoint"):
        load_mission(f)  # auto: a route with no points is not a route to fly
    with pytest.raises(MissionError, match=r"--gpx-points route: the file holds no <rtept>"):
        load_mission(f, gpx_points="route")
    f.write_text(
        '<gpx version="1.1" creator="t"><rte><name>a</name></rte>'
        '<rte><name>b</name><rtept lat="1.5" lon="2.5"/></rte></gpx>'
    )
    with pytest.raises(MissionError, match=r"route 1 'a' \(0 points\) holds no <rtept> points"):
        load_mission(f)
    assert [w.lat_deg for w in load_mission(f, route="b").waypoints] == [1.5]
