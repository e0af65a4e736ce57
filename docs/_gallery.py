"""The gallery's image scraper: sphinx-gallery's matplotlib scraper, after the rule every figure obeys.

A figure of an example whose axes lack a unit or show a code identifier fails the documentation
build (crosschain._plotting.style.label_problems, the rule tests/test_figures.py applies to the
figures the library writes). Named in docs/conf.py as "_gallery.scraper" (a string: a function
object in the configuration could not be cached).
"""

from __future__ import annotations


def scraper(block, block_vars, gallery_conf, **kwargs):
    import matplotlib.pyplot as plt
    from sphinx_gallery.scrapers import matplotlib_scraper

    from crosschain._plotting.style import axes_labels, label_problems

    for num in plt.get_fignums():
        problems = label_problems(axes_labels(plt.figure(num)))
        if problems:
            raise ValueError(f"{block_vars['src_file']}: figure {num}: " + "; ".join(problems))
    return matplotlib_scraper(block, block_vars, gallery_conf, **kwargs)
