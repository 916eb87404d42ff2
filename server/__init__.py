"""The Robobarista crowd platform: FastAPI app, SQLAlchemy models, services.

The server imports :mod:`robobarista_core`; the core never imports the server.
Start it with ``python -m server.cli serve`` (see ``server/README.md``).
"""
