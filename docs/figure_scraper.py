"""Sphinx-Gallery's image scraper for the package's plots (``conf.py`` names this module)."""

from __future__ import annotations


def scrape(block, block_vars, gallery_conf):
    """Sphinx-Gallery scraper for the package's plots, which are ``matplotlib.figure.Figure`` objects made without
    pyplot: every new Figure the example's namespace holds is saved and shown."""
    from matplotlib.figure import Figure
    from sphinx_gallery.scrapers import figure_rst

    seen = block_vars.setdefault("_hopfcochlea_seen", set())
    paths = []
    for value in list(block_vars["example_globals"].values()):
        if isinstance(value, Figure) and id(value) not in seen:
            seen.add(id(value))
            path = next(block_vars["image_path_iterator"])
            value.savefig(path, dpi=100)
            paths.append(path)
    return figure_rst(paths, gallery_conf["src_dir"])


def _get_sg_image_scraper():
    """The hook by which Sphinx-Gallery finds a scraper named by its module."""
    return scrape
