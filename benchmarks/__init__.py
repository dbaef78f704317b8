"""gpsnav speed benchmarks: each module prints one JSON object; `python -m benchmarks` runs all."""
