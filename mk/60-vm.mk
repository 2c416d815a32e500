# vcan test infrastructure and the HIL suite (tests/hil), see scripts/vm/README.md.
# The host kernel of our machines has no CAN: scripts/vm/run.sh boots a small QEMU/TCG VM with a
# stock Debian kernel (vcan as a module) and runs the suite inside, in ONE boot per `make test`.
# Where the host has vcan (a bench PC, most CI runners), run.sh runs the suite directly.
.PHONY: test-hil vm-kernel

VM_RUN       := scripts/vm/run.sh
HIL_TIMEOUT  ?= 1200
HIL_PYTEST   := pytest -p no:cacheprovider -o addopts= -q -rs --durations=8 --rootdir tests/hil tests/hil
HIL_ARGS     ?=

# pcw-fw comes from mk/30-app.mk. While that fragment is absent the firmware tests skip (and say
# so); once it exists the binary is a prerequisite and its tests are required to run.
HIL_FW       := $(if $(wildcard mk/30-app.mk),$(BUILD)/host/pcw-fw)
HIL_SIL_REF  := $(BUILD)/hil/sil-ref.json
HIL_ENV      := PCW_HIL_REQUIRE_FW=$(if $(HIL_FW),1,0) PCW_FW=$(abspath $(BUILD)/host/pcw-fw) \
                PCW_HIL_SIL_REF=$(abspath $(HIL_SIL_REF))
HIL_SIL_LIB  := $(if $(wildcard mk/30-app.mk),$(BUILD)/host/libpcw_sil.so)

# The SIL reference of the HIL move, computed natively (seconds here, minutes inside the VM).
$(HIL_SIL_REF): host_sim/pcwsim/hil.py host_sim/pcwsim/sil.py $(wildcard host_sim/pcwsim/plant/*.py) \
                $(HIL_SIL_LIB) | venv
	@mkdir -p $(@D)
	@$(PY) -m pcwsim.hil sil --goal 0.2 0.1 0 --out $@ >/dev/null

vm-kernel:
	@scripts/vm/fetch-kernel.sh

TEST_STEPS += test-hil
# Byte-compiled natively first: compiling in the TCG guest costs seconds per module.
HIL_PYC      = @$(PY) -m compileall -q tests/hil protocol/pcwproto host_sim/pcwsim tools/pcwtool >/dev/null

test-hil: venv $(HIL_FW) $(if $(HIL_SIL_LIB),$(HIL_SIL_REF))
	$(HIL_PYC)
	@$(VM_RUN) --timeout $(HIL_TIMEOUT) '$(HIL_ENV) $(HIL_PYTEST) $(HIL_ARGS)'

# Issue 4's HIL run on its own: pcw-fw, the plant process and `pcwtool move` on vcan (in the VM
# here, directly where vcan exists), checked against the same move in SIL. Record: out/hil.json.
HIL_GOAL ?= 0.2 0.1 0
hil: venv $(BUILD)/host/pcw-fw $(HIL_SIL_LIB)
	@mkdir -p $(BUILD)/hil $(OUT)
	$(HIL_PYC)
	@$(PY) -m pcwsim.hil sil --goal $(HIL_GOAL) --out $(BUILD)/hil/sil.json
	@$(VM_RUN) --timeout $(HIL_TIMEOUT) --out $(BUILD)/vm/hil \
	  '$(PY) -m pcwsim.hil run --goal $(HIL_GOAL) --sil $(abspath $(BUILD))/hil/sil.json --out $$PCW_VM_OUT/hil.json'
	@cp $(BUILD)/vm/hil/hil.json $(OUT)/hil.json && echo "make hil: record in $(OUT)/hil.json"
