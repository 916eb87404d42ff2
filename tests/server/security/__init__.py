"""Issue 9's findings, one module each, as an attacker would try them (each test failed
on the code before the fix): 01 forged tokens on default settings, 02 the first
admin's password, 03 locking all work by flooding, 04 borrowed identities, 05 rate
limits keyed on client headers, 06 user names leaking by timing, 07 security headers
and the worker's credential, 08 weak settings in production, 09 a reused idempotency
key, 10 loose types, 11 chunked bodies and 403/404 telling ids apart. Tests that take
``client``/``db``/``db_url`` run on SQLite and PostgreSQL."""
