"""`shadelab lecture`: every point of the shading lecture as a scene, a figure and a measured number.

Layout: `registry` lists the figures; `fig_*` modules draw them with a `Gallery`
(`gallery`); `plots` draws profile plots with Pillow; `page` writes index.html;
`command` runs it all. docs/lecture.md explains how to add a figure.
"""
