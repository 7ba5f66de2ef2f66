"""A sphinx-gallery image scraper for the figures ctrsim's plotting functions return.

ctrsim.viz builds `matplotlib.figure.Figure` objects without pyplot (so the library
never touches a GUI backend), and sphinx-gallery's own matplotlib scraper only sees the
figures pyplot manages. This scraper saves every Figure bound to a name of the example
that it has not saved yet, after each code block, in the order they were made; figures
made with pyplot are left to the matplotlib scraper.
"""

from __future__ import annotations

from pathlib import PurePosixPath
from typing import Any

_SAVED: dict[str, set[int]] = {}  # example file -> ids of the figures already saved


def _figures(value: Any) -> list[Any]:
    from matplotlib.figure import Figure

    if isinstance(value, Figure):
        return [value]
    if isinstance(value, list | tuple):
        return [v for v in value if isinstance(v, Figure)]
    return []


def figure_scraper(block: Any, block_vars: dict[str, Any], gallery_conf: dict[str, Any]) -> str:
    import matplotlib.pyplot as plt
    from sphinx_gallery.scrapers import figure_rst

    managed = {id(plt.figure(n)) for n in plt.get_fignums()}
    saved = _SAVED.setdefault(str(block_vars["src_file"]), set())
    found = []
    for value in list(block_vars["example_globals"].values()):
        for fig in _figures(value):
            if id(fig) not in saved and id(fig) not in managed and fig not in found:
                found.append(fig)
    paths = []
    for fig, path in zip(found, block_vars["image_path_iterator"], strict=False):
        fig.savefig(PurePosixPath(path), dpi=90)
        saved.add(id(fig))
        paths.append(path)
    return figure_rst(paths, gallery_conf["src_dir"])
