"""The positioning MCU's half: geodesy, bearings, heading error, reaching, the paper's law.

No re-exports: import from the module that holds a name (``gpsnav.guidance.geodesy``,
``gpsnav.guidance.law``, ...), so that importing one pure leaf (as the fake vehicle does with
geodesy) loads nothing else.
"""
