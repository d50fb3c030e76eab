"""Adaptive quality: per object, the shading mode and level of detail that meet an
error budget at least cost, or the most accurate that fit a frame-time budget.

ladder: levels of detail (tessellation, or decimation cached on disk);
reference: the truth each probe is measured against; error: ꟻLIP and friends;
choose: the decision, pure; session: probes, references and renderers on a context.
"""
