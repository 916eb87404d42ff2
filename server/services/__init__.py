"""Database logic as plain keyword-only functions, callable without HTTP.

- :mod:`.datasets`: import a core ``Dataset`` into the database, export it back exactly
- :mod:`.seeding`: which trajectory an assignment starts from (never across folds)
- :mod:`.sessions`: marketplace entry, sessions, assignment selection, completion
- :mod:`.demonstrations`: validate and store a submitted demonstration
- :mod:`.payloads`: what the editor receives for an assignment
- :mod:`.admins`: admin accounts
"""
