"""pcwproto: the CAN protocol of protocol/pcw.dbc for Python (cantools), E2E CRC and counters."""
