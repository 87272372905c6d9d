"""``towfmu explore``: the stability explorer in the browser (a Bokeh server page on 127.0.0.1).

:mod:`towfmu.explore.state` computes every view from the closed form (no web library);
:mod:`towfmu.explore.simulation` runs the co-simulation in a child process (progress, cancel);
:mod:`towfmu.explore.app` builds the page; :mod:`towfmu.explore.server` serves it.
"""
