"""auv_control.analysis.plots builds figures without pyplot and saves PNGs."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from auv_control.analysis.plots import AxisSeries, gains_figure, save, tracking_figure

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def _run(label: str, *, gains: bool = True, ref_offset: float = 0.0, n: int = 200) -> AxisSeries:
    t = np.linspace(0.0, 20.0, n)
    ref = 0.5 + 0.2 * np.sin(0.3 * t) + ref_offset
    actual = ref - 0.05 * np.exp(-t)
    k1 = 1.0 + 0.1 * t if gains else None
    k2 = 2.0 + 0.2 * t if gains else None
    return AxisSeries(label=label, t=t, ref=ref, actual=actual, tau=np.cos(t), k1=k1, k2=k2)


def test_tracking_figure_has_three_panels_with_a_line_per_run_plus_the_reference():
    fig = tracking_figure('Depth', 'm', 'N', [_run('IAGSTA'), _run('AGSTA')])
    assert isinstance(fig, Figure)
    axes = fig.get_axes()
    assert len(axes) == 3
    assert [len(ax.lines) for ax in axes] == [3, 2, 2]
    ref_line = axes[0].lines[0]
    assert ref_line.get_color() == 'k'
    assert ref_line.get_linestyle() == '--'
    assert 'm' in axes[0].get_ylabel()
    assert 'N' in axes[2].get_ylabel()
    assert axes[2].get_xlabel() == 'time (s)'
    assert all(ax.get_title() for ax in axes)
    assert all(ax.get_legend() is not None for ax in axes)
    assert tuple(fig.get_size_inches()) == pytest.approx((8.0, 8.0))


def test_tracking_figure_draws_each_differing_reference():
    fig = tracking_figure('Depth', 'm', 'N', [_run('IAGSTA'), _run('AGSTA', ref_offset=0.1)])
    assert len(fig.get_axes()[0].lines) == 4


def test_tracking_figure_plots_ref_minus_actual_as_error_and_can_wrap_it():
    t = np.linspace(0.0, 1.0, 5)
    run = AxisSeries('IAGSTA', t, ref=np.full(5, 179.0), actual=np.full(5, -179.0), tau=np.zeros(5))
    raw = tracking_figure('Yaw', 'deg', 'N m', [run]).get_axes()[1].lines[0].get_ydata()
    wrapped = tracking_figure('Yaw', 'deg', 'N m', [run], error_wrap=360.0).get_axes()[1].lines[0].get_ydata()
    np.testing.assert_allclose(raw, 358.0)
    np.testing.assert_allclose(wrapped, -2.0)


def test_gains_figure_has_k1_and_k2_panels_and_skips_runs_without_gains():
    fig = gains_figure('Yaw', [_run('IAGSTA'), _run('AGSTA'), _run('PID', gains=False)])
    axes = fig.get_axes()
    assert len(axes) == 2
    assert [len(ax.lines) for ax in axes] == [2, 2]
    assert [ln.get_label() for ln in axes[0].lines] == ['IAGSTA', 'AGSTA']
    assert axes[1].get_xlabel() == 'time (s)'
    assert tuple(fig.get_size_inches()) == pytest.approx((8.0, 5.0))


def test_runs_keep_the_papers_colours():
    fig = gains_figure('Depth', [_run('AGSTA'), _run('IAGSTA')])
    assert [ln.get_color() for ln in fig.get_axes()[0].lines] == ['tab:blue', 'tab:red']


def test_save_writes_a_non_empty_png_and_creates_the_directory(tmp_path):
    out = save(tracking_figure('Depth', 'm', 'N', [_run('IAGSTA')]), tmp_path / 'a' / 'b' / 'depth.png')
    assert out == tmp_path / 'a' / 'b' / 'depth.png'
    data = out.read_bytes()
    assert data.startswith(PNG_MAGIC)
    assert len(data) > 1000
    assert save(gains_figure('Depth', [_run('IAGSTA')]), tmp_path / 'gains.png').stat().st_size > 1000


def test_save_refuses_a_non_png_path(tmp_path):
    with pytest.raises(ValueError, match=r'path: expected a \.png file'):
        save(gains_figure('Depth', [_run('IAGSTA')]), tmp_path / 'gains.pdf')


def test_plots_never_import_pyplot(tmp_path):
    code = (
        'import sys, numpy as np\n'
        'from auv_control.analysis.plots import AxisSeries, gains_figure, save, tracking_figure\n'
        't = np.linspace(0.0, 1.0, 5)\n'
        'r = AxisSeries("IAGSTA", t, ref=t, actual=t, tau=t, k1=t, k2=t)\n'
        f'save(tracking_figure("Depth", "m", "N", [r]), {str(tmp_path / "t.png")!r})\n'
        f'save(gains_figure("Depth", [r]), {str(tmp_path / "g.png")!r})\n'
        'assert "matplotlib.pyplot" not in sys.modules, "pyplot was imported"\n'
    )
    subprocess.run([sys.executable, '-c', code], check=True, cwd=Path(__file__).resolve().parents[3])


def test_axis_series_rejects_mismatched_lengths():
    t = np.linspace(0.0, 1.0, 5)
    with pytest.raises(ValueError, match=r"AxisSeries 'X': tau has length 4, t has 5"):
        AxisSeries('X', t, ref=t, actual=t, tau=np.zeros(4))
    with pytest.raises(ValueError, match=r"AxisSeries 'X': k2 has length 3"):
        AxisSeries('X', t, ref=t, actual=t, tau=t, k1=t, k2=np.zeros(3))
    with pytest.raises(ValueError, match=r"AxisSeries 'X': actual must be finite"):
        AxisSeries('X', t, ref=t, actual=np.full(5, np.nan), tau=t)


def test_axis_series_arrays_are_read_only_copies():
    t = np.linspace(0.0, 1.0, 5)
    run = AxisSeries('X', t, ref=t, actual=t, tau=t)
    t[0] = 99.0
    assert run.t[0] == 0.0
    with pytest.raises(ValueError, match='read-only'):
        run.ref[0] = 1.0


def test_figures_reject_empty_runs_and_runs_without_gains():
    with pytest.raises(ValueError, match=r'runs: need at least one'):
        tracking_figure('Depth', 'm', 'N', [])
    with pytest.raises(ValueError, match=r'runs: no run has an adaptive gain'):
        gains_figure('Depth', [_run('PID', gains=False)])
    with pytest.raises(ValueError, match=r'error_wrap: must be a positive period'):
        tracking_figure('Yaw', 'deg', 'N m', [_run('IAGSTA')], error_wrap=0.0)


def test_spectrum_figure_names_each_runs_chatter():
    from auv_control.analysis import plots
    t = np.arange(3000) * 0.01
    runs = [plots.AxisSeries(name, t, 0 * t, 0 * t, a * np.sin(2 * np.pi * 3.0 * t))
            for name, a in (('A', 1.0), ('B', 0.1))]
    fig = plots.spectrum_figure('depth', 'N', runs)
    labels = [h.get_label() for h in fig.axes[0].get_lines() if not h.get_label().startswith('_')]
    assert len(labels) == 2 and '0.707 N' in labels[0] and '0.0707 N' in labels[1]


@pytest.mark.parametrize('make', [lambda r: tracking_figure('Depth', 'm', 'N', r), lambda r: gains_figure('Yaw', r)])
def test_save_lays_out_once_and_writes_the_pixels_of_a_plain_savefig(tmp_path, make):
    from PIL import Image

    from auv_control.analysis.plots import DPI
    rng = np.random.default_rng(8)
    t = np.linspace(0.0, 60.0, 3001)
    runs = [AxisSeries(lab, t, np.sin(t), np.sin(t) + 0.1 * rng.standard_normal(t.size),
                       40 * rng.standard_normal(t.size), np.cumsum(rng.random(t.size)), rng.random(t.size))
            for lab in ('IAGSTA', 'AGSTA')]
    fig = make(runs)
    engine, dpi = fig.get_layout_engine(), fig.get_dpi()
    save(fig, tmp_path / 'a.png')
    assert fig.get_layout_engine() is engine and fig.get_dpi() == dpi  # the figure is left as it was
    make(runs).savefig(tmp_path / 'b.png', format='png', dpi=DPI)
    a, b = (np.asarray(Image.open(tmp_path / n)) for n in ('a.png', 'b.png'))
    assert a.shape == b.shape and np.array_equal(a, b)
