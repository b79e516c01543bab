#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "analyze_command.hpp"
#include "rheovane/analysis/transitions.hpp"
#include "rheovane/analysis/welch.hpp"

namespace fs = std::filesystem;
using rheovane::cli::run_analyze;

namespace {

struct Run {
  int rc;
  std::string out, err;
};

Run analyze(const std::vector<std::string>& args) {
  std::ostringstream o, e;
  const int rc = run_analyze(args, o, e);
  return {rc, o.str(), e.str()};
}

// One folder per test: ctest -j runs each case as its own process, and two cases writing the
// same run.h5 at once made JsonOutputAndJsonErrors fail now and then.
fs::path tmpdir() {
  const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path d = fs::path(RHEOVANE_BINARY_DIR) / "tests" / "analysis" / "cli_tmp" / (test ? test->name() : "shared");
  fs::create_directories(d);
  return d;
}

std::vector<std::vector<std::string>> rows(const std::string& csv) {
  std::vector<std::vector<std::string>> r;
  std::istringstream in(csv);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::string cur;
    for (char c : line) {
      if (c == ',') {
        f.push_back(cur);
        cur.clear();
      } else {
        cur += c;
      }
    }
    f.push_back(cur);
    r.push_back(f);
  }
  return r;
}

void write_h5_doubles(hid_t g, const char* name, const std::vector<double>& v) {
  const hsize_t n = v.size();
  const hid_t sp = H5Screate_simple(1, &n, nullptr);
  const hid_t ds = H5Dcreate2(g, name, H5T_IEEE_F64LE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Dclose(ds);
  H5Sclose(sp);
}

// A run file in the daemon's layout: two points and the omega(f) table.
fs::path make_run_file() {
  const fs::path p = tmpdir() / "run.h5";
  const hid_t f = H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  const hid_t entry = H5Gcreate2(f, "entry", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  {
    const double amplitude_mm = 0.4;
    const hid_t as = H5Screate(H5S_SCALAR);
    const hid_t at = H5Acreate2(entry, "amplitude_mm", H5T_IEEE_F64LE, as, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(at, H5T_NATIVE_DOUBLE, &amplitude_mm);
    H5Aclose(at);
    H5Sclose(as);
  }
  const hid_t points = H5Gcreate2(entry, "points", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  for (int k = 0; k < 2; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "point_%03d", k);
    const hid_t pg = H5Gcreate2(points, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const double fhz = 30.0 + 10.0 * k;
    const hid_t as = H5Screate(H5S_SCALAR);
    const hid_t at = H5Acreate2(pg, "frequency_hz", H5T_IEEE_F64LE, as, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(at, H5T_NATIVE_DOUBLE, &fhz);
    H5Aclose(at);
    H5Sclose(as);
    std::vector<double> t, th, z;
    for (int i = 0; i < 4000; ++i) {
      const double ti = i / 1000.0;
      t.push_back(ti);
      th.push_back((1.0 + k) * ti);                                   // omega 1, 2 rad/s
      z.push_back(1e-4 * std::sin(2 * std::numbers::pi * fhz * ti));  // 0.1 mm
    }
    for (const char* log : {"theta", "dz"}) {
      const hid_t lg = H5Gcreate2(pg, log, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      write_h5_doubles(lg, "time", t);
      write_h5_doubles(lg, "value", std::string(log) == "theta" ? th : z);
      H5Gclose(lg);
    }
    H5Gclose(pg);
  }
  H5Gclose(points);
  const hid_t data = H5Gcreate2(entry, "data", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  std::vector<double> fr, w, e;
  for (int i = 0; i < 40; ++i) {
    const double fhz = 10.0 + i;
    fr.push_back(fhz);
    w.push_back(fhz <= 25 ? 0.0 : 2.0 * (1 - std::exp(-(fhz / 25 - 1) / 0.15)));
    e.push_back(0.02);
  }
  write_h5_doubles(data, "frequency", fr);
  write_h5_doubles(data, "omega", w);
  write_h5_doubles(data, "omega_errors", e);  // the daemon's (NeXus) name
  H5Gclose(data);
  H5Gclose(entry);
  H5Fclose(f);
  return p;
}

}  // namespace

TEST(AnalyzeCli, OmegaFromCsv) {
  const fs::path p = tmpdir() / "theta.csv";
  {
    std::ofstream o(p);
    o.precision(17);
    o << "# vane angle\ntime_s,theta_rad\n";
    for (int i = 0; i < 1000; ++i) o << i * 0.01 << "," << std::fmod(5.0 * i * 0.01, 2 * std::numbers::pi) << "\n";
  }
  const auto r = analyze({"omega", p.string(), "--wrap", "2pi"});
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto t = rows(r.out);
  ASSERT_GE(t.size(), 2u);
  EXPECT_EQ(t[0][0], "omega_rad_s");
  EXPECT_NEAR(std::stod(t[1][0]), 5.0, 1e-9);
  const auto inst = analyze({"omega", p.string(), "--wrap", "2pi", "--instantaneous", "0.2"});
  ASSERT_EQ(inst.rc, 0) << inst.err;
  const auto ti = rows(inst.out);
  EXPECT_EQ(ti[0][1], "omega_rad_s");
  EXPECT_NEAR(std::stod(ti[500][1]), 5.0, 1e-9);
}

TEST(AnalyzeCli, PsdFromCsvEqualsLibrary) {
  const fs::path p = tmpdir() / "dz.csv";
  std::vector<double> x;
  {
    std::ofstream o(p);
    o.precision(17);
    o << "t,dz_mm\n";
    for (int i = 0; i < 3000; ++i) {
      x.push_back(0.3 * std::sin(0.7 * i) + 0.01 * std::cos(0.011 * i * i));
      o << i / 200.0 << "," << x.back() << "\n";
    }
  }
  const auto r = analyze({"psd", p.string(), "--nperseg", "300", "--noverlap", "100", "--window", "hamming",
                          "--detrend", "linear", "--scaling", "spectrum"});
  ASSERT_EQ(r.rc, 0) << r.err;
  rheovane::analysis::WelchOptions o;
  o.fs = 200.0;
  o.nperseg = 300;
  o.noverlap = 100;
  o.window = rheovane::analysis::Window::hamming;
  o.detrend = rheovane::analysis::Detrend::linear;
  o.scaling = rheovane::analysis::Scaling::spectrum;
  const auto s = rheovane::analysis::welch(x, o);
  const auto t = rows(r.out);
  ASSERT_EQ(t.size(), s.power.size() + 1);
  for (std::size_t k = 0; k < s.power.size(); ++k) {
    EXPECT_NEAR(std::stod(t[k + 1][0]), s.frequency_hz[k], 1e-9);
    EXPECT_NEAR(std::stod(t[k + 1][1]), s.power[k], 1e-12 * s.power[k] + 1e-300);
  }
  const auto peaks = analyze({"psd", p.string(), "--fs", "200", "--nperseg", "400", "--peaks", "22.28169"});
  ASSERT_EQ(peaks.rc, 0) << peaks.err;
  EXPECT_NE(peaks.out.find("period_doubling_index"), std::string::npos);
}

TEST(AnalyzeCli, TransitionsFromCsvWithRepeats) {
  const fs::path p = tmpdir() / "sweep.csv";
  {
    std::ofstream o(p);
    o << "f,omega,err\n";
    for (int rep = 0; rep < 3; ++rep)
      for (int i = 0; i < 40; ++i) {
        const double f = 10.0 + i;
        const double w = f <= 25 ? 0.0 : 2.0 * (1 - std::exp(-(f / 25 - 1) / 0.15));
        o << f << "," << w + 0.01 * ((i * 7 + rep * 3) % 5 - 2) << ",0.02\n";
      }
  }
  const auto r = analyze({"transitions", p.string(), "--amplitude-mm", "0.4", "--classify"});
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto t = rows(r.out);
  ASSERT_GT(t.size(), 8u);
  EXPECT_EQ(t[1][0], "moving");
  EXPECT_EQ(t[1][1], "1");
  EXPECT_EQ(t[3][0], "f1_hz");
  EXPECT_NEAR(std::stod(t[3][1]), 25.0, 1.0);
  EXPECT_EQ(t[5][0], "f2_hz");
  EXPECT_EQ(t[5][1], "");  // monotone: no f2
  EXPECT_NE(r.out.find("theory_f1_hz"), std::string::npos);
  EXPECT_NE(r.out.find("fluidized"), std::string::npos);
}

TEST(AnalyzeCli, RunFileOmegaPsdTransitions) {
  const fs::path p = make_run_file();
  const auto all = analyze({"omega", p.string()});
  ASSERT_EQ(all.rc, 0) << all.err;
  const auto t = rows(all.out);
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[0][0], "point");
  EXPECT_NEAR(std::stod(t[2][2]), 2.0, 1e-9);
  EXPECT_NEAR(std::stod(t[2][1]), 40.0, 1e-12);
  const auto one = analyze({"omega", p.string(), "--point", "0"});
  ASSERT_EQ(one.rc, 0) << one.err;
  EXPECT_NEAR(std::stod(rows(one.out)[1][0]), 1.0, 1e-9);
  // PSD of dz in mm^2/Hz: a 0.1 mm sine carries 0.005 mm^2.
  const auto psd = analyze({"psd", p.string(), "--point", "1", "--nperseg", "1000"});
  ASSERT_EQ(psd.rc, 0) << psd.err;
  double total = 0;
  const auto pr = rows(psd.out);
  for (std::size_t k = 1; k < pr.size(); ++k) total += std::stod(pr[k][1]) * 1.0;  // 1 Hz bins
  EXPECT_NEAR(total, 0.005, 1e-4);
  const auto need_point = analyze({"psd", p.string()});
  EXPECT_EQ(need_point.rc, 2);
  EXPECT_NE(need_point.err.find("--point"), std::string::npos);
  const auto missing = analyze({"omega", p.string(), "--point", "7"});
  EXPECT_EQ(missing.rc, 2);
  const auto tr = analyze({"transitions", p.string()});
  ASSERT_EQ(tr.rc, 0) << tr.err;
  EXPECT_NEAR(std::stod(rows(tr.out)[3][1]), 25.0, 1.0);
  EXPECT_NE(tr.out.find("bootstrap_resamples,400"), std::string::npos) << tr.out;  // errors were read
  EXPECT_NE(tr.out.find("amplitude_mm,0.40000000000000002"), std::string::npos) << tr.out;
  EXPECT_NE(tr.out.find("theory_f1_hz"), std::string::npos);
}

TEST(AnalyzeCli, BadInputsExitWithUsage) {
  EXPECT_EQ(analyze({"omega", "/nonexistent/file.csv"}).rc, 2);
  const fs::path p = tmpdir() / "bad.csv";
  {
    std::ofstream o(p);
    o << "t,v\n0,1\n1,abc\n";
  }
  const auto r = analyze({"omega", p.string()});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("not a number"), std::string::npos);
  const fs::path q = tmpdir() / "ok.csv";
  {
    std::ofstream o(q);
    for (int i = 0; i < 100; ++i) o << i << "," << i << "\n";
  }
  const auto w = analyze({"psd", q.string(), "--window", "kaiser"});
  EXPECT_EQ(w.rc, 2);
  EXPECT_NE(w.err.find("window"), std::string::npos);
  EXPECT_EQ(analyze({"psd", q.string(), "--nperseg", "16", "--noverlap", "16"}).rc, 2);
  EXPECT_EQ(analyze({}).rc, 2);
}

// Issue 15 item 7: the units in the column's name and the daemon's own nperseg by default.
TEST(AnalyzeCli, PsdSaysItsUnitsAndDefaultsToTheDaemonsSegment) {
  const fs::path p = make_run_file();
  const auto psd = analyze({"psd", p.string(), "--point", "1"});
  ASSERT_EQ(psd.rc, 0) << psd.err;
  const auto t = rows(psd.out);
  EXPECT_EQ(t[0][1], "psd_mm2_per_hz");
  const fs::path q = tmpdir() / "long.csv";
  {
    std::ofstream o(q);
    for (int i = 0; i < 4096; ++i) o << i / 1500.0 << "," << std::sin(0.3 * i) << "\n";
  }
  const auto csv = analyze({"psd", q.string()});
  ASSERT_EQ(csv.rc, 0) << csv.err;
  EXPECT_EQ(rows(csv.out)[0][1], "psd_units2_per_hz");
  EXPECT_EQ(rows(csv.out).size(), 1024u / 2 + 1 + 1) << "nperseg 1024 gives 513 bins (and the header)";
}

// Hard input is refused with what was wrong, not turned into results that look fine.
TEST(AnalyzeCli, HardInputIsRefusedWithTheReason) {
  const fs::path one = tmpdir() / "one.csv", big = tmpdir() / "big.csv", dup = tmpdir() / "dup.csv";
  {
    std::ofstream o(one);
    o << "t,v\n0,1\n";
    std::ofstream b(big);
    b.precision(17);
    for (int i = 0; i < 2000; ++i) b << i / 1000.0 << "," << 1e300 * std::sin(0.3 * i) << "\n";
    std::ofstream d(dup);
    for (int i = 0; i < 200; ++i) d << (i / 2) / 100.0 << "," << 0.1 * i << "\n";
  }
  const auto r1 = analyze({"psd", one.string()});
  EXPECT_EQ(r1.rc, 2);
  EXPECT_NE(r1.err.find("at least 8 valid samples; it has 1"), std::string::npos) << r1.err;
  for (const char* what : {"psd", "omega"}) {
    const auto r = analyze({what, big.string()});
    EXPECT_EQ(r.rc, 2) << what << ": " << r.out;
    EXPECT_NE(r.err.find("overflow when squared"), std::string::npos) << r.err;
    const auto d = analyze({what, dup.string()});
    EXPECT_EQ(d.rc, 2) << what << ": " << d.out;
    EXPECT_NE(d.err.find("time stamps must increase"), std::string::npos) << d.err;
  }
  const auto few = analyze({"omega", one.string()});
  EXPECT_EQ(few.rc, 2);
  EXPECT_NE(few.err.find("at least 3 valid samples"), std::string::npos) << few.err;
}

// --json: the same table as an array of objects, and errors as an object on stdout.
TEST(AnalyzeCli, JsonOutputAndJsonErrors) {
  const fs::path p = make_run_file();
  const auto tr = analyze({"--json", "transitions", p.string()});
  ASSERT_EQ(tr.rc, 0) << tr.err;
  const auto j = nlohmann::json::parse(tr.out);
  ASSERT_TRUE(j.is_array());
  bool f1 = false;
  for (const auto& row : j) {
    if (row["quantity"] == "f1_hz") {
      f1 = true;
      EXPECT_NEAR(row["value"].get<double>(), 25.0, 1.0);
      EXPECT_TRUE(row["error"].is_number());
    }
  }
  EXPECT_TRUE(f1) << tr.out;
  const auto bad = analyze({"--json", "omega", p.string(), "--point", "7"});
  EXPECT_EQ(bad.rc, 2);
  const auto e = nlohmann::json::parse(bad.out);
  EXPECT_EQ(e["error"]["exit_code"], 2);
  EXPECT_NE(e["error"]["message"].get<std::string>().find("point 7"), std::string::npos) << bad.out;
}
