#!/usr/bin/python3
"""Third-party client check: Debian's pyvisa-py talks to the virtual SCPI instruments through
TCPIP SOCKET resources, exactly as it would to a 33500B or DP832 on port 5025. Exit code 0 when
every exchange gives what the real instruments give; a message on stderr otherwise.

usage: pyvisa_client.py FG_PORT PSU_PORT
"""
import sys

import pyvisa


def check(cond, what):
    if not cond:
        print("pyvisa check failed: " + what, file=sys.stderr)
        sys.exit(1)


def main():
    fg_port, psu_port = sys.argv[1], sys.argv[2]
    rm = pyvisa.ResourceManager("@py")
    fg = rm.open_resource(f"TCPIP0::127.0.0.1::{fg_port}::SOCKET", read_termination="\n",
                          write_termination="\n", timeout=2000)
    idn = fg.query("*IDN?")
    check(idn.split(",")[1] == "33522B", "function generator *IDN? = " + idn)
    fg.write("*CLS")
    fg.write(":OUTPUT1:LOAD INFINITY;:SOURCE1:FUNCTION SINUSOID;:SOURCE1:FREQUENCY 250;"
             ":SOURCE1:VOLT:UNIT VPP;:SOURCE1:VOLT 2.5;:SOURCE1:VOLT:OFFSET 0")
    fg.write("OUTPUT1 ON")
    check(fg.query("SYST:ERR?") == '+0,"No error"', "error queue not empty after the 33500B setup")
    appl = fg.query("APPL?").strip('"')
    func, nums = appl.split(" ")
    f, a, o = (float(x) for x in nums.split(","))
    check(func == "SIN" and f == 250.0 and a == 2.5 and o == 0.0, "APPL? = " + appl)
    check(fg.query_ascii_values("OUTP:LOAD?")[0] == 9.9e37, "OUTP:LOAD? is not INF")
    check(fg.query("OUTP?") == "1", "output not on")
    fg.write("VOLT:UNIT DBM")  # not valid into high Z: the 33500B queues -221
    err = fg.query("SYST:ERR?")
    check(err.startswith("-221,"), "expected a -221 settings conflict, got " + err)
    fg.write("OUTP OFF")
    fg.close()

    psu = rm.open_resource(f"TCPIP0::127.0.0.1::{psu_port}::SOCKET", read_termination="\n",
                           write_termination="\n", timeout=2000)
    check(psu.query("*IDN?").startswith("RIGOL TECHNOLOGIES,DP832"), "supply *IDN?")
    psu.write(":APPL CH1,3,0.5")
    psu.write(":OUTP CH1,ON")
    check(psu.query(":OUTP? CH1") == "ON", "supply output")
    v = float(psu.query(":MEAS:VOLT? CH1"))
    check(abs(v - 3.0) < 0.05, f"measured {v} V")
    psu.write(":INST:NSEL 2;:SOUR:VOLT 12")
    check(float(psu.query(":SOUR2:VOLT?")) == 12.0, "channel 2 voltage via INST:NSEL")
    psu.write(":OUTP CH1,OFF")
    check(psu.query("SYST:ERR?") == '+0,"No error"', "supply error queue")
    psu.close()
    rm.close()
    print("pyvisa-py: both instruments answered as the real ones do")


if __name__ == "__main__":
    main()
