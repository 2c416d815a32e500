"""pcwproto: the CAN protocol of protocol/pcw.dbc for Python (cantools), E2E CRC and counters,
bus-load computation.

    import pcwproto
    msg = pcwproto.encode("HostHeartbeat", {}, counter=0)      # a python-can Message
    frame = pcwproto.decode(msg)                                # validated, or ProtocolError

The host's commands, heartbeat, goals and parameter requests need a host session (their CRC is
bound to it, pcwproto.fresh): a host uses the project's host node, pcwproto.node.HostNode.
"""
from pcwproto.busload import BusLoad, bus_load, classic_frame_bits, fd_frame_bits, max_control_rate
from pcwproto.codec import (BadCounter, BadCrc, BadLength, Decoder, Frame, OutOfRange,
                            ProtocolError, UnknownMessage, decode, encode, encode_data, message)
from pcwproto.dbc import (DBC_PATH, control_period_s, cycle_s, is_session_bound, load_database,
                          min_gap_s, mux_pages, protocol_version, signal_max, signal_scale)
from pcwproto.e2e import (Check, CounterReceiver, CounterSender, crc8_j1850, frame_counter,
                          frame_crc, protect, verify)
from pcwproto.fresh import FreshReceiver, FreshSender, SessionKey, fresh_crc, fresh_protect

PROTOCOL_VERSION = protocol_version()

__all__ = [
    "BadCounter", "BadCrc", "BadLength", "BusLoad", "Check", "CounterReceiver", "CounterSender",
    "FreshReceiver", "FreshSender", "SessionKey", "fresh_crc", "fresh_protect",
    "DBC_PATH", "Decoder", "control_period_s", "cycle_s", "is_session_bound", "min_gap_s",
    "mux_pages",
    "signal_max", "signal_scale", "Frame", "OutOfRange", "PROTOCOL_VERSION", "ProtocolError",
    "UnknownMessage", "bus_load", "classic_frame_bits", "crc8_j1850", "decode", "encode",
    "encode_data", "fd_frame_bits", "frame_counter", "frame_crc", "load_database",
    "max_control_rate", "message", "protect", "protocol_version", "verify",
]
