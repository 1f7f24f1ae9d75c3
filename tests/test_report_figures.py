"""The report's SVGs drawn once (reports.figures) keep the extent savefig(bbox_inches="tight")
gives, so no label is cut off: text beyond the axes on every side, a figure legend above the
figure, rotated tick labels, an annotation past the right edge."""

import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest

from reports.figures import save_svg, tight_extent

SIZE = re.compile(r'<svg[^>]* width="([\d.]+)pt" height="([\d.]+)pt" viewBox="0 0 ([\d.]+) ([\d.]+)"')


def _figure_with_text_everywhere(legend_above: bool):
    fig, axes = plt.subplots(1, 2, figsize=(5.5, 3.2), sharey=True)
    for i, ax in enumerate(axes):
        ax.bar(["a long method name", "bitterli2020", "tokuyoshi2024"], [1e-3, 3e-3 * (i + 1), 2e-3])
        ax.plot([0, 2], [2e-3, 1e-3], "k--", label=f"front {i}")
        ax.tick_params(axis="x", labelrotation=30, labelsize=7)
        ax.set_title(f"panel {i}", fontsize=8)
    axes[0].set_ylabel("relative MSE")
    axes[1].annotate("spatial_k=3, f=0.5 (past the edge)", (2, 3e-3), xytext=(2.4, 3.2e-3), fontsize=6)
    if legend_above:
        fig.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, frameon=False)
        fig.tight_layout()
    else:
        axes[1].legend(fontsize=7)  # loc="best": placed at draw time
    return fig


def _size(path) -> tuple[float, ...]:
    match = SIZE.search(path.read_text())
    assert match, "no <svg width height viewBox> header"
    return tuple(float(v) for v in match.groups())


@pytest.mark.parametrize("legend_above", [False, True])
def test_svg_drawn_once_has_the_tight_extent(tmp_path, legend_above):
    tight = _figure_with_text_everywhere(legend_above)
    tight.savefig(tmp_path / "tight.svg", format="svg", bbox_inches="tight")
    plt.close(tight)
    save_svg(_figure_with_text_everywhere(legend_above), tmp_path / "once.svg")
    assert _size(tmp_path / "once.svg") == pytest.approx(_size(tmp_path / "tight.svg"), abs=1e-5)
    # the same text, in the same order (matplotlib writes each string as a comment by its glyphs)
    comments = [re.findall(r"<!-- (.*?) -->", (tmp_path / n).read_text()) for n in ("tight.svg", "once.svg")]
    assert comments[0] == comments[1] and "spatial_k=3, f=0.5 (past the edge)" in comments[1]


def test_tight_extent_holds_every_text_and_leaves_the_figure_as_it_was():
    fig = _figure_with_text_everywhere(legend_above=True)
    dpi, size = fig.dpi, fig.get_size_inches().copy()
    extent = tight_extent(fig)
    assert fig.dpi == dpi and np.array_equal(fig.get_size_inches(), size)
    fig.canvas.draw()  # places the legends' texts (Agg)
    renderer = fig.canvas.get_renderer()
    inches = fig.dpi_scale_trans.inverted()
    texts = [t for t in fig.findobj(matplotlib.text.Text) if t.get_visible() and t.get_text()]
    assert len(texts) > 10
    for t in texts:
        box = t.get_window_extent(renderer).transformed(inches)
        # Agg's hinted glyphs measure a little other than the SVG's outlines: 0.05 inch of slack
        assert extent.x0 - 0.05 <= box.x0 and box.x1 <= extent.x1 + 0.05, t.get_text()
        assert extent.y0 - 0.05 <= box.y0 and box.y1 <= extent.y1 + 0.05, t.get_text()
    plt.close(fig)
