"""Looking inside a render: probe (every term of a pixel), passes, the analytic reference,
image comparison and metrics, the stage benchmark.
"""
