"""lbmdem: couples discrete element codes (YADE, LAMMPS) to lbm-server (water and air between grains).

The compiled part is ``lbmdem._native`` (Rust, pyo3, abi3 for CPython >= 3.11); this package
re-exports its public names. ``lbmdem.yade.couple`` is the YADE helper,
``lbmdem.lammps.couple`` the LAMMPS one, ``lbmdem.coupling`` what both share.

    Bridge            one coupled session: spawns ``lbm-server serve``, exchanges grain states
                      for forces and torques over iceoryx2 shared memory (docs/protocol.md)
    PROTOCOL_VERSION  wire protocol version this build speaks (protocol::PROTOCOL_VERSION)
    LbmdemError       raised by lbmdem (a RuntimeError)
    FLAG_*            request flags for Bridge.exchange: DIAGNOSTICS (reductions and guards),
                      FRAME (a VTK frame), ANALYSIS (saturation, suction, clusters, bubbles),
                      CHECKPOINT (the fluid state to out_dir/checkpoint.lbm; Bridge(resume=...))
    server_path()     the lbm-server executable: $LBMDEM_SERVER, else the copy in this package's
                      directory (put there by scripts/build_plugin.sh), else PATH
"""

from ._native import FLAG_ANALYSIS, FLAG_CHECKPOINT, FLAG_DIAGNOSTICS, FLAG_FRAME, PROTOCOL_VERSION, Bridge, LbmdemError, server_path

__all__ = ["FLAG_ANALYSIS", "FLAG_CHECKPOINT", "FLAG_DIAGNOSTICS", "FLAG_FRAME", "PROTOCOL_VERSION", "Bridge", "LbmdemError", "server_path"]
