"""The state server: the shared occupancy map of the multi-robot exploration system.

Library modules (usable in-process by the batch simulator): `config`, `grid`, `update`, `fill`,
`coverage`, `engine`. Process side: `service` (Zenoh), `journal`, `records`, `mcap_log`,
`report`, and the CLI in `__main__`.
"""
__version__ = "0.1.0"
