"""The closed loop, written once: a controller on the plant over a batch of days
(:mod:`~lbcx.loop.simulate`), and each day's KPIs from what it did (:mod:`~lbcx.loop.metrics`)."""
