/* pcw_types.c - status names. */
#include "pcw/pcw_types.h"

const char *pcw_status_str(pcw_status_t status)
{
    switch (status) {
    case PCW_OK: return "PCW_OK";
    case PCW_ERR_ARG: return "PCW_ERR_ARG";
    case PCW_ERR_NONFINITE: return "PCW_ERR_NONFINITE";
    case PCW_ERR_RANGE: return "PCW_ERR_RANGE";
    case PCW_ERR_SINGULAR: return "PCW_ERR_SINGULAR";
    case PCW_ERR_INFEASIBLE: return "PCW_ERR_INFEASIBLE";
    case PCW_ERR_BUSY: return "PCW_ERR_BUSY";
    case PCW_ERR_NOT_READY: return "PCW_ERR_NOT_READY";
    case PCW_ERR_INVALID_PARAMS: return "PCW_ERR_INVALID_PARAMS";
    }
    return "PCW_ERR_?";
}
