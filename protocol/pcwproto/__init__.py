"""pcwproto: the CAN protocol of protocol/pcw.dbc for Python (cantools), E2E CRC and counters,
bus-load computation.

    import pcwproto
    msg = pcwproto.encode("HostHeartbeat", {}, counter=0)      # a python-can Message
    frame = pcwproto.decode(msg)                                # validated, or ProtocolError
"""
from pcwproto.busload import BusLoad, bus_load, classic_frame_bits, fd_frame_bits, max_control_rate
from pcwproto.codec import (BadCounter, BadCrc, BadLength, Decoder, Frame, OutOfRange,
                            ProtocolError, UnknownMessage, decode, encode, encode_data, message)
from pcwproto.dbc import (DBC_PATH, control_period_s, cycle_s, load_database, min_gap_s,
                          mux_pages, protocol_version, signal_max, signal_scale)
from pcwproto.e2e import (Check, CounterReceiver, CounterSender, crc8_j1850, frame_counter,
                          frame_crc, protect, verify)

PROTOCOL_VERSION = protocol_version()

__all__ = [
    "BadCounter", "BadCrc", "BadLength", "BusLoad", "Check", "CounterReceiver", "CounterSender",
    "DBC_PATH", "Decoder", "control_period_s", "cycle_s", "min_gap_s", "mux_pages",
    "signal_max", "signal_scale", "Frame", "OutOfRange", "PROTOCOL_VERSION", "ProtocolError",
    "UnknownMessage", "bus_load", "classic_frame_bits", "crc8_j1850", "decode", "encode",
    "encode_data", "fd_frame_bits", "frame_counter", "frame_crc", "load_database",
    "max_control_rate", "message", "protect", "protocol_version", "verify",
]
