"""The onboard log as ArduPilot writes it: DataFlash ``.BIN`` files (``STATE_DIR/logs``).

* :mod:`~gcs_bridge.dataflash.format`: the binary format (pure);
* :mod:`~gcs_bridge.dataflash.messages`: the one table of messages (names, fields, units), which
  generates ``docs/logs.md``;
* :mod:`~gcs_bridge.dataflash.fields`: what each field holds, from the vehicle's log rows
  (:mod:`autopilot.logrow`), through :mod:`gcs_bridge.convert`; when each message is written;
* :mod:`~gcs_bridge.dataflash.content`: a log's encoding (its header, events, blocks of rows);
* :mod:`~gcs_bridge.dataflash.store`: the log directory (numbering, ``LASTLOG.TXT``, rotation; list,
  read, erase for a log download);
* :mod:`~gcs_bridge.dataflash.writer`: the writer thread behind a bounded queue (the vehicle's log sink).
"""
