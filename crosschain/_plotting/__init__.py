"""Every figure (matplotlib, imported lazily): the runs of the law, the paper's Figs. 6-9, the GIFs, the
steered sphere. Result classes appear here only for the type checker, so a result can draw itself."""
