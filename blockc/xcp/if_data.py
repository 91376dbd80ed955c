"""The A2L's XCP section: how a tool reaches the server (IF_DATA XCP) and the grammar of it.

IF_DATA is free-form in A2L: its grammar is in the file's A2ML. The grammar here is blockc's
own, written for this project: it declares the part of XCP's IF_DATA this server fills (the
protocol layer, the DAQ with its events, the UDP transport), in the standard's keywords and
order, so a tool that knows XCP's IF_DATA reads it as it reads any other slave's. What the
server says in IF_DATA is what it answers: MAX_CTO and MAX_DTO as CONNECT, the DAQ's limits and
timestamps as GET_DAQ_PROCESSOR_INFO and GET_DAQ_RESOLUTION_INFO, each event as
GET_DAQ_EVENT_INFO (the same names, numbers and cycles).
"""

from __future__ import annotations

import re

from ..codegen.sampling import SampleEvent
from .daq import MAX_DAQ, MAX_ENTRY, event_cycle, event_name
from .protocol import MAX_CTO, MAX_DTO

__all__ = ["A2ML", "if_data"]

A2ML = """\
    /begin A2ML
      block "IF_DATA" taggedunion if_data {
        "XCP" struct {
          taggedstruct {
            block "PROTOCOL_LAYER" struct {
              uint; uint; uint; uint; uint; uint; uint; uint;
              uchar;
              uint;
              enum { "BYTE_ORDER_MSB_LAST" = 0, "BYTE_ORDER_MSB_FIRST" = 1 };
              enum { "ADDRESS_GRANULARITY_BYTE" = 1, "ADDRESS_GRANULARITY_WORD" = 2,
                     "ADDRESS_GRANULARITY_DWORD" = 4 };
              taggedstruct {
                ("OPTIONAL_CMD" enum {
                  "GET_COMM_MODE_INFO" = 0xFB, "GET_ID" = 0xFA, "SET_MTA" = 0xF6,
                  "UPLOAD" = 0xF5, "SHORT_UPLOAD" = 0xF4, "BUILD_CHECKSUM" = 0xF3,
                  "DOWNLOAD" = 0xF0, "SHORT_DOWNLOAD" = 0xED, "CLEAR_DAQ_LIST" = 0xE3,
                  "SET_DAQ_PTR" = 0xE2, "WRITE_DAQ" = 0xE1, "SET_DAQ_LIST_MODE" = 0xE0,
                  "GET_DAQ_LIST_MODE" = 0xDF, "START_STOP_DAQ_LIST" = 0xDE,
                  "START_STOP_SYNCH" = 0xDD, "GET_DAQ_CLOCK" = 0xDC,
                  "GET_DAQ_PROCESSOR_INFO" = 0xDA, "GET_DAQ_RESOLUTION_INFO" = 0xD9,
                  "GET_DAQ_EVENT_INFO" = 0xD7, "FREE_DAQ" = 0xD6, "ALLOC_DAQ" = 0xD5,
                  "ALLOC_ODT" = 0xD4, "ALLOC_ODT_ENTRY" = 0xD3
                })*;
              };
            };
            block "DAQ" struct {
              enum { "STATIC" = 0, "DYNAMIC" = 1 };
              uint;
              uint;
              uchar;
              enum { "OPTIMISATION_TYPE_DEFAULT" = 0 };
              enum { "ADDRESS_EXTENSION_FREE" = 0, "ADDRESS_EXTENSION_ODT" = 1,
                     "ADDRESS_EXTENSION_DAQ" = 3 };
              enum { "IDENTIFICATION_FIELD_TYPE_ABSOLUTE" = 0,
                     "IDENTIFICATION_FIELD_TYPE_RELATIVE_BYTE" = 1,
                     "IDENTIFICATION_FIELD_TYPE_RELATIVE_WORD" = 2,
                     "IDENTIFICATION_FIELD_TYPE_RELATIVE_WORD_ALIGNED" = 3 };
              enum { "GRANULARITY_ODT_ENTRY_SIZE_DAQ_BYTE" = 1 };
              uchar;
              enum { "NO_OVERLOAD_INDICATION" = 0, "OVERLOAD_INDICATION_PID" = 1,
                     "OVERLOAD_INDICATION_EVENT" = 2 };
              taggedstruct {
                "PRESCALER_SUPPORTED" ;
                block "TIMESTAMP_SUPPORTED" struct {
                  uint;
                  enum { "NO_TIME_STAMP" = 0, "SIZE_BYTE" = 1, "SIZE_WORD" = 2,
                         "SIZE_DWORD" = 4 };
                  enum { "UNIT_1NS" = 0, "UNIT_10NS" = 1, "UNIT_100NS" = 2, "UNIT_1US" = 3,
                         "UNIT_10US" = 4, "UNIT_100US" = 5, "UNIT_1MS" = 6, "UNIT_10MS" = 7,
                         "UNIT_100MS" = 8, "UNIT_1S" = 9 };
                  taggedstruct { "TIMESTAMP_FIXED" ; };
                };
                (block "EVENT" struct {
                  char[101];
                  char[9];
                  uint;
                  enum { "DAQ" = 1, "STIM" = 2, "DAQ_STIM" = 3 };
                  uchar;
                  uchar;
                  uchar;
                  uchar;
                  taggedstruct { "CONSISTENCY" enum { "DAQ" = 0, "EVENT" = 1 }; };
                })*;
              };
            };
            block "XCP_ON_UDP_IP" struct {
              uint;
              uint;
              taggedunion { "HOST_NAME" char[256]; "ADDRESS" char[15]; };
            };
          };
        };
      };
    /end A2ML"""

_COMMANDS = ("GET_COMM_MODE_INFO", "GET_ID", "SET_MTA", "UPLOAD", "SHORT_UPLOAD",
             "BUILD_CHECKSUM", "DOWNLOAD", "SHORT_DOWNLOAD", "CLEAR_DAQ_LIST", "SET_DAQ_PTR",
             "WRITE_DAQ", "SET_DAQ_LIST_MODE", "GET_DAQ_LIST_MODE", "START_STOP_DAQ_LIST",
             "START_STOP_SYNCH", "GET_DAQ_CLOCK", "GET_DAQ_PROCESSOR_INFO",
             "GET_DAQ_RESOLUTION_INFO", "GET_DAQ_EVENT_INFO", "FREE_DAQ", "ALLOC_DAQ",
             "ALLOC_ODT", "ALLOC_ODT_ENTRY")
_TIMEOUT_MS = 1000  # T1: how long a master waits for a response
_IPV4 = re.compile(r"\d{1,3}(\.\d{1,3}){3}")


def _quoted(text: bytes, most: int) -> str:
    return '"' + text.decode("ascii")[:most].replace('"', "'").replace("\\", "/") + '"'


def if_data(events: list[SampleEvent], h: float, address: tuple[str, int]) -> list[str]:
    """The IF_DATA XCP lines of a program with `events` (frame `h` s) served at `address`."""
    lines = ["    /begin IF_DATA XCP", "      /begin PROTOCOL_LAYER",
             f"        0x0100 {_TIMEOUT_MS} {_TIMEOUT_MS} 0 0 0 0 0 {MAX_CTO} {MAX_DTO}",
             "        BYTE_ORDER_MSB_LAST ADDRESS_GRANULARITY_BYTE",
             *(f"        OPTIONAL_CMD {c}" for c in _COMMANDS),
             "      /end PROTOCOL_LAYER", "      /begin DAQ",
             f"        DYNAMIC {MAX_DAQ} {len(events)} 0 OPTIMISATION_TYPE_DEFAULT "
             "ADDRESS_EXTENSION_FREE",
             f"        IDENTIFICATION_FIELD_TYPE_ABSOLUTE GRANULARITY_ODT_ENTRY_SIZE_DAQ_BYTE "
             f"{MAX_ENTRY} NO_OVERLOAD_INDICATION",
             "        PRESCALER_SUPPORTED",
             "        /begin TIMESTAMP_SUPPORTED 1 SIZE_DWORD UNIT_1US /end TIMESTAMP_SUPPORTED"]
    for number, event in enumerate(events):
        cycle, unit = event_cycle(event, h)
        lines += [f"        /begin EVENT {_quoted(event_name(event), 100)} \"E{number}\" "
                  f"{number} DAQ 255 {cycle} {unit} 0",
                  "          CONSISTENCY DAQ", "        /end EVENT"]
    host, port = address
    # (ADDRESS is a dotted IPv4 address, HOST_NAME a name; a host given any other way is
    # refused when the server binds it)
    kind = "ADDRESS" if _IPV4.fullmatch(host) else "HOST_NAME"
    where = _quoted(host.encode("ascii", "replace"), 255)
    lines += ["      /end DAQ",
              f"      /begin XCP_ON_UDP_IP 0x0100 {port} {kind} {where} /end XCP_ON_UDP_IP",
              "    /end IF_DATA"]
    return lines
