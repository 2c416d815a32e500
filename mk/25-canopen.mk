# The drive bus (issue 15): CiA 402 drives described by protocol/canopen/drives.toml and the
# drive's EDS protocol/canopen/pcw_drive.eds. The build generates from them
#
# build/gen/canopen/pcw_drive_<node>.dcf   one DCF per drive (the values the controller writes)
# build/gen/pcw_cia402_cfg.h              those SDO writes, node IDs, COB-IDs, PDO offsets, scales
#
# (protocol/canopen/gen_dcf.py, which checks every value against the EDS with python canopen).
CANOPEN_DIR   := protocol/canopen
CANOPEN_SRC   := $(CANOPEN_DIR)/drives.toml $(CANOPEN_DIR)/pcw_drive.eds $(CANOPEN_DIR)/gen_dcf.py \
                 protocol/pcwproto/drivebus.py
CANOPEN_CFG_H := $(BUILD)/gen/pcw_cia402_cfg.h
CANOPEN_DCF_DIR := $(BUILD)/gen/canopen

.PHONY: canopen
ALL_TARGETS += canopen
canopen: $(CANOPEN_CFG_H)

$(CANOPEN_CFG_H): $(CANOPEN_SRC) | $(VENV_STAMP)
	@mkdir -p $(@D)
	@$(PY) $(CANOPEN_DIR)/gen_dcf.py $(CANOPEN_DCF_DIR) $@
	@touch $@
