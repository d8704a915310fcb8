# Equivalent mutants: surviving cosmic-ray mutants that cannot change any observable behaviour,
# so no test can kill them.  tools/mutation.py report leaves them out of the score.
# Each entry is matched on module, operator, the original line and the mutated line (whitespace
# collapsed), so it survives line moves; if the line is edited, the entry stops matching and the
# mutant shows up again as a survivor to be judged anew.
#
# - module: pipescan/tof/firmware.py
#   operator: core/NumberReplacer
#   line: "<original source line, stripped>"
#   mutated: "<mutated source line, stripped>"
#   reason: why no input can tell them apart
[]
