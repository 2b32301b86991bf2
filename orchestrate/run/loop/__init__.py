"""The step loop, generated for one system.

In: a plan (prepared calls, buses) and the parts each concern (algorithm, staging,
recorder) writes. Out: a loop that runs the steps chunk by chunk, written as Python
(``loopsource``, ``step_loop``) or as C (``csource``), compiled by the system C compiler and
cached by the hash of its source (``ccompile``), called through ctypes (``cloop``); and the
loop stage of a run (``sequence``): the initialisation, the steps with their recovery, the
last row, every FMI call of the run in order. ``buses``: which value bus each type travels
on, and the buses' numpy types (the plan, the recorder and the loops share them).
"""
