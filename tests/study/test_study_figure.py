"""The paper's Fig. 5 (``ltsc_control.study.figure``, ``ltsc study analyse --plot``).

What is drawn is checked twice: on the matplotlib artists (one dashed line per participant
through its P, N, L values, one marker shape each, the N − L points, the star) and on the
PNG's pixels (its size, its variance, every participant's colour present where an empty
rendering of the same axes has none of it).
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from ltsc_control.cli.main import main
from ltsc_control.study.analysis import SignedRankParams, analyse_study
from ltsc_control.study.data import load_study
from ltsc_control.study.figure import (
    NO_TLX_NOTE,
    Figure5Data,
    StudyFigureError,
    build_figure5,
    figure_size_px,
    participant_style,
    write_figure5,
)

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "docs" / "study_example.csv"


def _example(alpha: float = 0.05) -> Figure5Data:
    data = load_study(EXAMPLE)
    return Figure5Data.from_study(data, analyse_study(data, params=SignedRankParams(alpha=alpha)))


def _without_tlx(figure: Figure5Data) -> Figure5Data:
    """The same study as a simulated one: no TLX ratings."""
    return dataclasses.replace(
        figure,
        workload=None,
        participants=tuple(dataclasses.replace(p, tlx=None) for p in figure.participants),
    )


def _pixels(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"), dtype=np.int16)


def _colour_count(pixels: np.ndarray, rgb: tuple[float, float, float], tol: int = 12) -> int:
    target = np.array([round(255 * c) for c in rgb], dtype=np.int16)
    return int(np.all(np.abs(pixels - target) <= tol, axis=-1).sum())


def test_the_figure_data_are_the_files_values() -> None:
    figure = _example()
    assert [p.participant for p in figure.participants] == [f"s0{i}" for i in range(1, 7)]
    s02 = figure.participants[1]
    assert s02.group == 2 and s02.label() == "s02 (P-L-N)"
    assert dict(s02.duration_s) == {"P": 389.5, "N": 198.0, "L": 131.5}
    assert s02.tlx is not None
    # raw TLX: the mean of the six ratings of the file's rows
    assert s02.tlx["N"] == pytest.approx((55 + 40 + 45 + 35 + 60 + 40) / 6)
    assert figure.has_tlx and figure.workload is not None and figure.workload.w_plus == 21
    assert figure.duration.w_plus == 20


def _axes_lines(axes: Any) -> list[Any]:
    return [
        line
        for line in axes.get_lines()
        if line.get_label() and not line.get_label().startswith("_")
    ]


def test_four_panels_dashed_lines_per_participant_and_the_stars() -> None:
    data = _example()
    figure = build_figure5(data)
    top_left, top_right, bottom_left, bottom_right = figure.axes
    for axes, metric in ((top_left, "duration_s"), (top_right, "tlx")):
        lines = _axes_lines(axes)
        assert len(lines) == 6
        for index, (line, series) in enumerate(zip(lines, data.participants, strict=True)):
            values = series.duration_s if metric == "duration_s" else series.tlx
            assert values is not None
            assert line.get_linestyle() == "--"
            assert list(line.get_xdata()) == [0, 1, 2]  # P, N, L
            assert list(line.get_ydata()) == [values["P"], values["N"], values["L"]]
            assert (line.get_marker(), line.get_color()) == participant_style(index)
    assert len({line.get_marker() for line in _axes_lines(top_left)}) == 6
    for axes, result in ((bottom_left, data.duration), (bottom_right, data.workload)):
        assert result is not None
        points = [line for line in axes.get_lines() if line.get_linestyle() == "None"]
        differences = sorted(float(line.get_ydata()[0]) for line in points)
        expected = sorted(
            (p.duration_s if axes is bottom_left else p.tlx)["N"]  # type: ignore[index]
            - (p.duration_s if axes is bottom_left else p.tlx)["L"]  # type: ignore[index]
            for p in data.participants
        )
        assert differences == pytest.approx(expected)
        texts = [text.get_text() for text in axes.texts]
        assert texts == ["*"]
        assert f"W = {result.w_plus:g}" in axes.get_title()
        assert f"exact p = {result.p:.3f}" in axes.get_title()
    tiny = dataclasses.replace(data, duration=dataclasses.replace(data.duration, exact_p=2e-5))
    assert "exact p < 0.001," in build_figure5(tiny).axes[2].get_title()
    # At alpha = 0.02 the duration (p = 0.031) is not significant, the task load (0.016) is.
    strict = build_figure5(_example(alpha=0.02))
    assert [t.get_text() for t in strict.axes[2].texts] == ["n.s."]
    assert [t.get_text() for t in strict.axes[3].texts] == ["*"]


def test_the_png_has_its_size_and_shows_every_participant(tmp_path: Path) -> None:
    data = _example()
    path = write_figure5(data, tmp_path / "fig5.png")
    assert path == tmp_path / "fig5.png" and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # as any new file, not mkstemp's
    pixels = _pixels(path)
    assert figure_size_px(data) == (1000, 800)
    assert pixels.shape == (800, 1000, 3)
    assert pixels.std() > 20.0  # not a blank page

    # The same axes with nothing drawn on them, as the reference.
    empty = build_figure5(data)
    for axes in empty.axes:
        for artist in [*axes.lines, *axes.texts]:
            artist.remove()
    for legend in empty.legends:
        legend.remove()
    reference = tmp_path / "empty.png"
    empty.savefig(reference, dpi=100)
    blank = _pixels(reference)
    assert blank.shape == pixels.shape
    ink = (pixels.sum(axis=-1) < 600).sum()
    blank_ink = (blank.sum(axis=-1) < 600).sum()
    assert ink > blank_ink + 5000, (ink, blank_ink)
    for index in range(len(data.participants)):
        _, colour = participant_style(index)
        # markers and dashes: hundreds of pixels of each participant's colour
        assert _colour_count(pixels, colour) > 300, index
        assert _colour_count(blank, colour) == 0


def test_without_tlx_the_figure_is_the_duration_column_and_says_so(tmp_path: Path) -> None:
    data = _without_tlx(_example())
    figure = build_figure5(data)
    assert len(figure.axes) == 2
    assert NO_TLX_NOTE in figure.get_suptitle()
    path = write_figure5(data, tmp_path / "duration.png")
    assert figure_size_px(data) == (550, 800)
    pixels = _pixels(path)
    assert pixels.shape == (800, 550, 3)
    for index in range(6):
        assert _colour_count(pixels, participant_style(index)[1]) > 150


def test_an_unwritable_path_is_an_error_and_leaves_no_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    data = _example()
    with pytest.raises(
        StudyFigureError, match=r"no/such/folder/f\.png: cannot write: No such file"
    ):
        write_figure5(data, tmp_path / "no" / "such" / "folder" / "f.png")
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    with pytest.raises(StudyFigureError, match="cannot write: Not a directory"):
        write_figure5(data, a_file / "f.png")

    from matplotlib.figure import Figure

    def disk_full(*_args: Any, **_kwargs: Any) -> None:
        raise OSError(28, "No space left on device")

    target = tmp_path / "out" / "fig.png"
    target.parent.mkdir()
    target.write_bytes(b"the previous figure")
    monkeypatch.setattr(Figure, "savefig", disk_full)
    with pytest.raises(StudyFigureError, match=r"fig\.png: cannot write: No space left on device"):
        write_figure5(data, target)
    assert target.read_bytes() == b"the previous figure"  # kept, not half-overwritten
    assert sorted(p.name for p in target.parent.iterdir()) == ["fig.png"]  # no temp file


def test_cli_plot_option_writes_the_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "fig5.png"
    assert main(["study", "analyse", str(EXAMPLE), "--plot", str(out)]) == 0
    text = capsys.readouterr().out
    assert "task duration (s)" in text  # the analysis is printed as before
    assert text.endswith(f"\nfigure (Fig. 5, duration and task load): {out}\n")
    assert _pixels(out).shape == (800, 1000, 3)

    assert main(["study", "analyse", str(EXAMPLE), "--plot", str(tmp_path / "x" / "f.png")]) == 2
    err = capsys.readouterr().err
    bad = tmp_path / "x" / "f.png"
    assert err == f"ltsc study analyse: error: {bad}: cannot write: No such file or directory\n"


def test_cli_without_tlx_says_so_on_stdout(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # A study file with empty TLX columns is a simulated study's; until the data file reads
    # one, the same study is handed to the CLI without its ratings.
    unrated = _without_tlx(_example())
    monkeypatch.setattr(Figure5Data, "from_study", classmethod(lambda cls, data, report: unrated))
    out = tmp_path / "duration.png"
    assert main(["study", "analyse", str(EXAMPLE), "--plot", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.endswith(f"\nfigure (Fig. 5, duration only: {NO_TLX_NOTE}): {out}\n")
    assert _pixels(out).shape == (800, 550, 3)


def test_ltsc_imports_neither_matplotlib_nor_rclpy_unless_asked() -> None:
    code = (
        "import sys; from ltsc_control.cli.main import main; "
        f"rc = main(['study', 'analyse', {str(EXAMPLE)!r}]); "
        "print(rc, 'matplotlib' in sys.modules, 'rclpy' in sys.modules)"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert done.stdout.splitlines()[-1] == "0 False False"
