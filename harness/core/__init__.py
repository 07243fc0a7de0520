"""The model: genome -> network parameters -> commands -> evaluation -> scores.

Nothing here imports an engine at import time; ``evaluate`` loads one through ``backends``.
"""
