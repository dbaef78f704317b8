"""The service: the only place with state over time (navigator) and the asyncio wiring."""
