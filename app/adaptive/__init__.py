"""Adaptive quality: per object, the shading mode and level of detail that meet the error
budgets (mean ꟻLIP and worst tile) at least predicted cost, or the most accurate that fit
a frame-time budget.

choose: the searches, pure; cost: the cost model; ladder, decimate: levels of detail;
reference, flip, error: the truth, ꟻLIP and the figures; levels, plan, work, session: the
decision on a GL context; decision, decision_cache, render_auto: `render --mode auto`;
timing: the one frame-timing loop; prepare: a first draw's costs in stages.
"""
