# vcan test infrastructure and the HIL suite (tests/hil), see scripts/vm/README.md.
# The host kernel of our machines has no CAN: scripts/vm/run.sh boots a small QEMU/TCG VM with a
# stock Debian kernel (vcan as a module) and runs the suite inside, in ONE boot per `make test`.
# Where the host has vcan (a bench PC, most CI runners), run.sh runs the suite directly.
.PHONY: test-hil vm-kernel vm-shell-check

VM_RUN       := scripts/vm/run.sh
HIL_TIMEOUT  ?= 600
HIL_PYTEST   := pytest -p no:cacheprovider -o addopts= -q -rs --durations=8 --rootdir tests/hil tests/hil
HIL_ARGS     ?=

# pcw-fw comes from mk/30-app.mk. While that fragment is absent the firmware tests skip (and say
# so); once it exists the binary is a prerequisite and its tests are required to run.
HIL_FW       := $(if $(wildcard mk/30-app.mk),$(BUILD)/host/pcw-fw)
HIL_ENV      := PCW_HIL_REQUIRE_FW=$(if $(HIL_FW),1,0) PCW_FW=$(abspath $(BUILD)/host/pcw-fw)

vm-kernel:
	@scripts/vm/fetch-kernel.sh

TEST_STEPS += test-hil
test-hil: venv $(HIL_FW)
	@$(VM_RUN) --timeout $(HIL_TIMEOUT) '$(HIL_ENV) $(HIL_PYTEST) $(HIL_ARGS)'
