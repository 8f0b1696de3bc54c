#include "atc/eval/cloud_io.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "atc/common/error.h"
#include "atc/common/file_io.h"

#include "utils/error_of.h"
#include "utils/test_meshes.h"

namespace atc::eval {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

class CloudIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("atc_cloud_io_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path Write(const std::string& name, const std::string& bytes) {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
  // The message of the atc::Error that reading a file of these bytes throws.
  std::string ReadError(const std::string& name, const std::string& bytes) {
    return ::atc::testing::ErrorOf([&] { ReadPointCloud(Write(name, bytes)); });
  }

  fs::path dir_;
};

// Coordinates with many significant digits, far from the origin.
Eigen::Matrix3Xd TestPoints(int n) {
  auto rng = atc::testing::MakeRng(61);
  std::uniform_real_distribution<double> u(-20, 20);
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i) p.col(i) = Eigen::Vector3d{1000 + u(rng), -500 + u(rng), u(rng)};
  return p;
}

template <typename T>
void Append(std::string* out, T v, bool big_endian) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big)) {
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  }
  out->append(b, sizeof(T));
}

// A PLY with a 'camera' element before the vertices, extra vertex
// properties (normal, colour) and a face list after them.
template <typename T>
std::string MakeBinaryPly(const Eigen::Matrix3Xd& p, bool big_endian) {
  const char* type = sizeof(T) == 8 ? "double" : "float";
  std::string s = "ply\nformat ";
  s += big_endian ? "binary_big_endian" : "binary_little_endian";
  s += " 1.0\ncomment made by atc tests\nelement camera 1\nproperty list uchar int ids\n";
  s += "property float fov\nelement vertex " + std::to_string(p.cols()) + "\n";
  s += std::string("property ") + type + " x\nproperty " + type + " y\nproperty " + type +
       " z\nproperty float nx\nproperty uchar red\nelement face 1\n"
       "property list uchar int vertex_indices\nend_header\n";
  Append<std::uint8_t>(&s, 2, big_endian);
  Append<std::int32_t>(&s, 7, big_endian);
  Append<std::int32_t>(&s, 8, big_endian);
  Append<float>(&s, 0.5f, big_endian);
  for (int i = 0; i < p.cols(); ++i) {
    for (int a = 0; a < 3; ++a) Append<T>(&s, static_cast<T>(p(a, i)), big_endian);
    Append<float>(&s, 1.0f, big_endian);
    Append<std::uint8_t>(&s, 200, big_endian);
  }
  Append<std::uint8_t>(&s, 3, big_endian);
  for (int k = 0; k < 3; ++k) Append<std::int32_t>(&s, k, big_endian);
  return s;
}

TEST_F(CloudIoTest, PlyBinaryFloatAndDoubleBothEndiannesses) {
  const Eigen::Matrix3Xd p = TestPoints(50);
  for (const bool big : {false, true}) {
    const PointCloud d = ReadPointCloud(Write("d.ply", MakeBinaryPly<double>(p, big)));
    ASSERT_EQ(d.points_mm.cols(), 50);
    EXPECT_TRUE(atc::testing::CompareMatrices(d.points_mm, p, 0.0)) << "double, big " << big;
    EXPECT_EQ(d.format, big ? "ply binary_big_endian" : "ply binary_little_endian");
    const PointCloud f = ReadPointCloud(Write("f.PLY", MakeBinaryPly<float>(p, big)));
    EXPECT_TRUE(atc::testing::CompareMatrices(f.points_mm, p.cast<float>().cast<double>(), 0.0));
  }
}

TEST_F(CloudIoTest, PlyAsciiWithExtraPropertiesAndUnits) {
  const std::string ply =
      "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty double x\r\n"
      "property double y\r\nproperty double z\r\nproperty uchar red\r\n"
      "element face 1\r\nproperty list uchar int vertex_indices\r\nend_header\r\n"
      "0.001 0.002 0.003 255\r\n1.5 -2.25 1e-3 0\r\n\r\n-1000.125 0 2 7\r\n3 0 1 2\r\n";
  const PointCloud m = ReadPointCloud(Write("a.ply", ply), {.unit = LengthUnit::kMetre});
  ASSERT_EQ(m.points_mm.cols(), 3);
  EXPECT_EQ(m.format, "ply ascii");
  EXPECT_NEAR(m.points_mm(2, 0), 3.0, 1e-12);
  EXPECT_NEAR(m.points_mm(0, 2), -1000125.0, 1e-6);
  const PointCloud mm = ReadPointCloud(dir_ / "a.ply");
  EXPECT_DOUBLE_EQ(mm.points_mm(1, 1), -2.25);
}

TEST_F(CloudIoTest, PlyErrorsNameFileAndPlace) {
  const fs::path bad_value =
      Write("v.ply",
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n1 2 3\n4 five 6\n");
  EXPECT_THAT([&] { ReadPointCloud(bad_value); },
              ThrowsMessage<Error>(HasSubstr("v.ply:9: vertex 1: property 'y' is not a number")));
  const fs::path count =
      Write("c.ply",
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n1 2 3 4\n");
  EXPECT_THAT([&] { ReadPointCloud(count); },
              ThrowsMessage<Error>(HasSubstr("c.ply:8: vertex 0: expected 3 values, found 4")));
  std::string truncated = MakeBinaryPly<double>(TestPoints(10), false);
  truncated.resize(truncated.size() - 100);
  EXPECT_THAT([&] { ReadPointCloud(Write("t.ply", truncated)); },
              ThrowsMessage<Error>(HasSubstr("binary data end inside 'vertex' record")));
  const fs::path no_z =
      Write("z.ply",
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
            "end_header\n1 2\n");
  EXPECT_THAT([&] { ReadPointCloud(no_z); }, ThrowsMessage<Error>(HasSubstr("lacks x, y or z")));
  EXPECT_THAT([&] { ReadPointCloud(Write("m.ply", "plx\n")); },
              ThrowsMessage<Error>(HasSubstr("m.ply:1: not a PLY file")));
  EXPECT_THAT(
      [&] {
        ReadPointCloud(
            Write("h.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"));
      },
      ThrowsMessage<Error>(HasSubstr("no end_header")));
  EXPECT_THAT([&] { ReadPointCloud(Write("k.ply", "ply\nformat ascii 1.0\nbogus 1\n")); },
              ThrowsMessage<Error>(HasSubstr("k.ply:3: unknown header keyword 'bogus'")));
  // The header rules are the mesh reader's (atc::ParsePlyHeader): one format
  // line, integer counts.
  EXPECT_THAT([&] { ReadPointCloud(Write("f.ply", "ply\nformat ascii 1.0\nformat ascii 1.0\n")); },
              ThrowsMessage<Error>(HasSubstr("f.ply:3: a second format line")));
  EXPECT_THAT(
      [&] { ReadPointCloud(Write("n.ply", "ply\nformat ascii 1.0\nelement vertex 1.0\n")); },
      ThrowsMessage<Error>(HasSubstr("n.ply:3: bad element count '1.0'")));
}

TEST_F(CloudIoTest, PlyNonFiniteIsErrorOrSkippedWithFlag) {
  Eigen::Matrix3Xd p = TestPoints(5);
  p(1, 3) = std::numeric_limits<double>::quiet_NaN();
  const fs::path f = Write("n.ply", MakeBinaryPly<double>(p, false));
  EXPECT_THAT([&] { ReadPointCloud(f); }, ThrowsMessage<Error>(HasSubstr("vertex 3 (byte offset")));
  const PointCloud c = ReadPointCloud(f, {.skip_non_finite = true});
  EXPECT_EQ(c.points_mm.cols(), 4);
  EXPECT_THAT(c.skipped, ::testing::ElementsAre("point 3"));
  EXPECT_DOUBLE_EQ(c.points_mm(0, 3), p(0, 4));
}

TEST_F(CloudIoTest, TextFormatsWithAndWithoutHeader) {
  const PointCloud csv = ReadPointCloud(Write(
      "a.csv", "# exported\nid,X [mm],Y [mm],Z [mm],intensity\n1,1.5,2.5,3.5,9\n2,4,5,6,9\n"));
  ASSERT_EQ(csv.points_mm.cols(), 2);
  EXPECT_DOUBLE_EQ(csv.points_mm(0, 0), 1.5);
  EXPECT_DOUBLE_EQ(csv.points_mm(2, 1), 6.0);
  EXPECT_EQ(csv.format, "text");
  const PointCloud reordered = ReadPointCloud(Write("r.csv", "z;y;x\n3;2;1\n"));
  EXPECT_TRUE(atc::testing::CompareMatrices(reordered.points_mm, Eigen::Vector3d(1, 2, 3), 0));
  const PointCloud tab = ReadPointCloud(Write("b.txt", "1\t2\t3\n4\t5\t6\n"));
  EXPECT_EQ(tab.points_mm.cols(), 2);
  const PointCloud xyz = ReadPointCloud(Write("c.xyz", "0.001 0.002 0.003 0.5 0.5 0.5\n"),
                                        {.unit = LengthUnit::kMetre});
  EXPECT_NEAR(xyz.points_mm(1, 0), 2.0, 1e-12);
  // CloudCompare writes "//X,Y,Z" (a comment for the parser): columns 1..3.
  const PointCloud cc = ReadPointCloud(Write("d.asc", "//X,Y,Z,R\n7,8,9,1\n"));
  EXPECT_DOUBLE_EQ(cc.points_mm(2, 0), 9.0);
}

TEST_F(CloudIoTest, TextErrorsNameFileAndLine) {
  const fs::path bad = Write("bad.csv", "x,y,z\n1,2,3\n4,oops,6\n");
  EXPECT_THAT([&] { ReadPointCloud(bad); }, ThrowsMessage<Error>(HasSubstr("bad.csv:3")));
  const fs::path short_row = Write("s.csv", "1,2,3\n4,5\n");
  EXPECT_THAT([&] { ReadPointCloud(short_row); }, ThrowsMessage<Error>(HasSubstr("s.csv:2")));
  const fs::path two_cols = Write("two.txt", "1 2\n3 4\n");
  EXPECT_THAT([&] { ReadPointCloud(two_cols); },
              ThrowsMessage<Error>(HasSubstr("at least 3 columns")));
  const fs::path no_z = Write("noz.csv", "x,y,w\n1,2,3\n");
  EXPECT_THAT([&] { ReadPointCloud(no_z); }, ThrowsMessage<Error>(HasSubstr("no 'z' column")));
  EXPECT_THAT([&] { ReadPointCloud(Write("a.obj", "v 1 2 3\n")); },
              ThrowsMessage<Error>(HasSubstr("unknown point-cloud extension '.obj'")));
  EXPECT_THAT([&] { ReadPointCloud(dir_ / "missing.csv"); },
              ThrowsMessage<Error>(HasSubstr("missing.csv")));
}

TEST_F(CloudIoTest, TextNanRowsSkippedOnlyWithFlag) {
  const fs::path f = Write("n.csv", "x,y,z\n1,2,3\nnan,5,6\n7,8,9\n");
  EXPECT_THAT([&] { ReadPointCloud(f); }, ThrowsMessage<Error>(HasSubstr("n.csv:3: non-finite")));
  const PointCloud c = ReadPointCloud(f, {.skip_non_finite = true});
  EXPECT_EQ(c.points_mm.cols(), 2);
  EXPECT_THAT(c.skipped, ::testing::ElementsAre("line 3"));
}

TEST_F(CloudIoTest, PcdBinaryRoundTripInBothPrecisions) {
  const Eigen::Matrix3Xd p = TestPoints(100);
  std::vector<double> d(100);
  for (int i = 0; i < 100; ++i) d[i] = 0.01 * i;
  WritePcdBinary(dir_ / "x.pcd", p, d, "d", PcdPrecision::kFloat64);
  const PointCloud c = ReadPointCloud(dir_ / "x.pcd");
  EXPECT_EQ(c.format, "pcd");
  EXPECT_TRUE(atc::testing::CompareMatrices(c.points_mm, p, 0.0));
  WritePcdBinary(dir_ / "f.pcd", p, {}, "d", PcdPrecision::kFloat32);
  const PointCloud f = ReadPointCloud(dir_ / "f.pcd");
  EXPECT_TRUE(atc::testing::CompareMatrices(f.points_mm, p.cast<float>().cast<double>(), 0.0));
  // Atomic write: no temporary left beside the file.
  int files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_)) ++files;
  EXPECT_EQ(files, 2);
  EXPECT_THROW(WritePcdBinary(dir_ / "bad.pcd", p, std::vector<double>(3)), Error);
  EXPECT_THROW(WritePcdBinary(dir_ / "bad.pcd", p, d, "two words"), Error);
}

TEST_F(CloudIoTest, PcdAsciiMalformedLineIsAnErrorWithLine) {
  const std::string header =
      "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
      "WIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n";
  const PointCloud ok = ReadPointCloud(Write("ok.pcd", header + "1 2 3\n4 5 6\n7 8 9.5\n"));
  ASSERT_EQ(ok.points_mm.cols(), 3);
  EXPECT_DOUBLE_EQ(ok.points_mm(2, 2), 9.5);
  // PCL alone would read these as zeros.
  EXPECT_THAT([&] { ReadPointCloud(Write("bad.pcd", header + "1 2 3\n4 abc 6\n7 8 9\n")); },
              ThrowsMessage<Error>(HasSubstr("bad.pcd:13")));
  EXPECT_THAT([&] { ReadPointCloud(Write("short.pcd", header + "1 2 3\n4 5\n7 8 9\n")); },
              ThrowsMessage<Error>(HasSubstr("short.pcd:13")));
  EXPECT_THAT([&] { ReadPointCloud(Write("few.pcd", header + "1 2 3\n4 5 6\n")); },
              ThrowsMessage<Error>(HasSubstr("few.pcd")));
  const fs::path nan = Write("nan.pcd", header + "1 2 3\nnan nan nan\n7 8 9\n");
  EXPECT_THAT([&] { ReadPointCloud(nan); },
              ThrowsMessage<Error>(HasSubstr("nan.pcd:13: point 1 has a non-finite")));
  const PointCloud skipped = ReadPointCloud(nan, {.skip_non_finite = true});
  EXPECT_EQ(skipped.points_mm.cols(), 2);
  EXPECT_THAT(skipped.skipped, ::testing::ElementsAre("line 13"));

  // PCL 1.13 counts each of these lines as a point of zeros and drops the
  // last real point (or reads "1,2,3" as one value), with a warning only.
  const auto error = [&](const std::string& name, const std::string& body) {
    return ReadError(name, header + body);
  };
  EXPECT_THAT(error("comment.pcd", "1 2 3\n# note\n4 5 6\n7 8 9\n"),
              HasSubstr("comment.pcd:13: expected 3 values per point"));
  EXPECT_THAT(error("comment3.pcd", "1 2 3\n# a b\n4 5 6\n7 8 9\n"),
              HasSubstr("comment3.pcd:13: value 1 '#' is not a number"));
  EXPECT_THAT(error("blanks.pcd", "1 2 3\n \t\n4 5 6\n7 8 9\n"),
              HasSubstr("blanks.pcd:13: expected 3 values per point"));
  EXPECT_THAT(error("crlf.pcd", "1 2 3\r\n\r\n4 5 6\r\n7 8 9\r\n"),
              HasSubstr("crlf.pcd:13: expected 3 values per point"));
  EXPECT_THAT(error("commas.pcd", "1,2,3\n4,5,6\n7,8,9\n"),
              HasSubstr("commas.pcd:12: expected 3 values per point"));
  EXPECT_THAT(error("names.pcd", "x y z\n1 2 3\n4 5 6\n"),
              HasSubstr("names.pcd:12: value 1 'x' is not a number"));
  EXPECT_THAT(error("junk.pcd", "1 2 3\n4 \x01\x7f 6\n7 8 9\n"), HasSubstr("junk.pcd:13: value 2 '?"
                                                                           "?' is not a number"));
  EXPECT_THAT(error("more.pcd", "1 2 3\n4 5 6\n7 8 9\n1 1 1\n"),
              HasSubstr("more.pcd:15: more data lines than the header's 3 points"));
  // Empty lines are skipped (by PCL too), CRLF line ends are fine.
  const PointCloud gaps = ReadPointCloud(Write("gaps.pcd", header + "1 2 3\n\n4 5 6\r\n7 8 9\n\n"));
  ASSERT_EQ(gaps.points_mm.cols(), 3);
  EXPECT_EQ(gaps.points_mm.col(2), Eigen::Vector3d(7, 8, 9));
}

// x, y, z are found among other fields and COUNTs, as PCL lays them out.
TEST_F(CloudIoTest, PcdAsciiFindsXyzAmongOtherFields) {
  const std::string header =
      "VERSION 0.7\nFIELDS normal z rgb x y\nSIZE 4 4 4 8 4\nTYPE F F U F F\n"
      "COUNT 3 1 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n";
  const PointCloud c =
      ReadPointCloud(Write("fields.pcd", header + "0 0 1 3 255 1 2\nnan 0 0 6 0 4 5\n"));
  ASSERT_EQ(c.points_mm.cols(), 2);
  EXPECT_EQ(c.points_mm.col(0), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(c.points_mm.col(1), Eigen::Vector3d(4, 5, 6));  // NaN elsewhere does not matter.
  const std::string counted =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 2 1\nWIDTH 1\nHEIGHT 1\n"
      "POINTS 1\nDATA ascii\n1 2 2 3\n";
  EXPECT_THAT([&] { ReadPointCloud(Write("count.pcd", counted)); },
              ThrowsMessage<Error>(HasSubstr("count.pcd: PCD field 'y' has COUNT 2")));
}

// The PCD header is checked before PCL reads the file: PCL 1.13 dereferences
// a null pointer on an empty file (tests/fuzz/regressions/cloud_pcd) and
// allocates POINTS x point size before it reads any data.
TEST_F(CloudIoTest, PcdHeaderIsCheckedBeforePclReadsTheFile) {
  const auto header = [](const std::string& points, const std::string& data) {
    return "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " +
           points + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + points + "\nDATA " + data +
           "\n";
  };
  EXPECT_THAT(ReadError("empty.pcd", ""), HasSubstr("empty.pcd: not a PCD file (no DATA line)"));
  EXPECT_THAT(ReadError("size.pcd", "FIELDS x y z\nSIZE 4 4\n"),
              HasSubstr("size.pcd:2: SIZE has 2 values for 3 FIELDS"));
  EXPECT_THAT(ReadError("type.pcd", "FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\n"),
              HasSubstr("type.pcd:3: field 3: TYPE 'F' with SIZE 2"));
  EXPECT_THAT(ReadError("key.pcd", "FIELDS x y z\nSIZES 4 4 4\n"),
              HasSubstr("key.pcd:2: unknown PCD header keyword 'SIZES'"));
  EXPECT_THAT(ReadError("wh.pcd",
                        "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nHEIGHT 2\n"
                        "POINTS 5\nDATA ascii\n"),
              HasSubstr("wh.pcd: WIDTH 3 x HEIGHT 2 != POINTS 5"));
  // Two billion points claimed by an ascii file of one line.
  EXPECT_THAT(ReadError("many.pcd", header("2000000000", "ascii") + "1 2 3\n"),
              HasSubstr("many.pcd: 1 data lines, the header says 2000000000 points"));
  EXPECT_THAT(ReadError("bin.pcd", header("3", "binary") + std::string(35, '\0')),
              HasSubstr("bin.pcd: binary data of 35 bytes, the header needs 36"));
  std::string sizes(8, '\0');
  const std::uint32_t claimed[2] = {1000, 36};
  std::memcpy(sizes.data(), claimed, sizeof(claimed));
  EXPECT_THAT(ReadError("c.pcd", header("3", "binary_compressed") + sizes),
              HasSubstr("c.pcd: binary_compressed size 1000 exceeds the 0 bytes in the file"));
  const std::uint32_t expand[2] = {0, 36};
  std::memcpy(sizes.data(), expand, sizeof(expand));
  EXPECT_THAT(ReadError("z.pcd", header("3", "binary_compressed") + sizes),
              HasSubstr("cannot decompress to 36 bytes"));
}

// PCL 1.13 keeps reading header lines after DATA (tests/fuzz/regressions/
// cloud_pcd/points_after_data.pcd): a data section starting with a header
// keyword would resize, rename or throw inside PCL, so it is refused with the
// line. A data section that merely starts with blank bytes is still read.
TEST_F(CloudIoTest, PcdDataThatPclWouldTakeForHeaderIsRefused) {
  const std::string header =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\n"
      "POINTS 1\nDATA binary\n";
  const auto error = [&](const std::string& name, const std::string& body) {
    return ReadError(name, header + body);
  };
  EXPECT_THAT(error("points.pcd", "POINTS 999999999999\n"),
              HasSubstr("points.pcd:10: data line starts with a PCD header keyword"));
  EXPECT_THAT(error("fields.pcd", "\n\n \vFIELDS a b c\n"),
              HasSubstr("fields.pcd:12: data line starts with a PCD header keyword"));
  EXPECT_THAT(error("comment.pcd", "# note\nDATA\n"),
              HasSubstr("comment.pcd:11: data line starts with a PCD header keyword"));
  EXPECT_THAT(error("data.pcd", "DATAxyz\n"), HasSubstr("data.pcd:10:"));
  // PCL ends the header at a line of blanks (here before FIELDS), a CRLF
  // file's empty line included.
  const std::string data(12, '\0');
  EXPECT_THAT(ReadError("blank.pcd", "# .PCD\n\t\n" + header + data),
              HasSubstr("blank.pcd:2: a header line of blanks only"));
  EXPECT_THAT(ReadError("crlf.pcd", "# .PCD\r\n\r\n" + header + data),
              HasSubstr("crlf.pcd:2: a header line of blanks only"));
  EXPECT_EQ(ReadError("empty_line.pcd", "# .PCD\n\n" + header + data), "no error");

  // 1, 2, 3 as float32: the first float's bytes hold no newline, so PCL's
  // header loop stops on that line and the data is read.
  std::string body(12, '\0');
  const float xyz[3] = {1.0F, 2.0F, 3.0F};
  std::memcpy(body.data(), xyz, sizeof(xyz));
  const PointCloud ok = ReadPointCloud(Write("ok.pcd", header + body));
  ASSERT_EQ(ok.points_mm.cols(), 1);
  EXPECT_EQ(ok.points_mm.col(0), Eigen::Vector3d(1, 2, 3));
}

// PLY counts are claims about the data: a short file fails with the "data
// end" error instead of allocating for the claim, and elements of no bytes
// are not walked record by record.
TEST_F(CloudIoTest, PlyCountsBeyondTheDataFailWithoutAllocating) {
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  EXPECT_THAT(
      [&] {
        ReadPointCloud(Write("big.ply", "ply\nformat ascii 1.0\nelement vertex 3000000000\n" + xyz +
                                            "end_header\n1 2 3\n"));
      },
      ThrowsMessage<Error>(HasSubstr("data end after 1 of 3000000000 'vertex' records")));
  EXPECT_THAT(
      [&] {
        ReadPointCloud(Write("l.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1\n" +
                                          xyz + "property list float uchar n\nend_header\n"));
      },
      ThrowsMessage<Error>(HasSubstr("l.ply:7: list length type 'float' is not an integer")));
  std::string junk =
      "ply\nformat binary_little_endian 1.0\nelement junk 3999999999\n"
      "element vertex 1\n" +
      xyz + "end_header\n";
  for (float v : {1.f, 2.f, 3.f}) Append(&junk, v, false);
  const PointCloud c = ReadPointCloud(Write("junk.ply", junk));
  ASSERT_EQ(c.points_mm.cols(), 1);
  EXPECT_EQ(c.points_mm.col(0), Eigen::Vector3d(1, 2, 3));
}

TEST_F(CloudIoTest, CsvWriterRoundTripsExactly) {
  const Eigen::Matrix3Xd p = TestPoints(200);
  std::vector<double> d(200, -0.123456789012345);
  WriteCloudCsv(dir_ / "out" / "r.csv", p, d);
  const std::string text = ReadFileToString(dir_ / "out" / "r.csv");
  EXPECT_EQ(text.substr(0, 8), "x,y,z,d\n");
  const PointCloud c = ReadPointCloud(dir_ / "out" / "r.csv");
  EXPECT_TRUE(atc::testing::CompareMatrices(c.points_mm, p, 0.0));
}

TEST(LengthUnit, Parses) {
  EXPECT_EQ(ParseLengthUnit("mm"), LengthUnit::kMillimetre);
  EXPECT_EQ(ParseLengthUnit("m"), LengthUnit::kMetre);
  EXPECT_THAT([] { ParseLengthUnit("in"); }, ThrowsMessage<Error>(HasSubstr("'in'")));
}

}  // namespace
TEST_F(CloudIoTest, TextHeaderGivesTheUnit) {
  const PointCloud m = ParseTextCloud("X [m],Y [m],Z [m]\n0.001,0.002,0.003\n", "m.csv");
  EXPECT_EQ(m.unit, LengthUnit::kMetre);
  EXPECT_EQ(m.unit_source, "header 'X [m]'");
  EXPECT_DOUBLE_EQ(m.points_mm(2, 0), 3.0);
  const PointCloud mm = ParseTextCloud("x(mm) y(mm) z(mm)\n1 2 3\n", "mm.txt");
  EXPECT_EQ(mm.unit, LengthUnit::kMillimetre);
  EXPECT_EQ(mm.unit_source, "header 'x(mm)'");
  // A bare header: the option's unit, else mm.
  const PointCloud bare = ParseTextCloud("x,y,z\n1,2,3\n", "b.csv", {.unit = LengthUnit::kMetre});
  EXPECT_EQ(bare.unit_source, "option");
  EXPECT_DOUBLE_EQ(bare.points_mm(0, 0), 1000.0);
  EXPECT_EQ(ParseTextCloud("1 2 3\n", "n.xyz").unit_source, "default");
  // The same unit as the option is fine; another is an error naming the column.
  EXPECT_NO_THROW(ParseTextCloud("x_m,y_m,z_m\n1,2,3\n", "a.csv", {.unit = LengthUnit::kMetre}));
  EXPECT_THAT(
      [] { ParseTextCloud("x_mm,y_mm,z_mm\n1,2,3\n", "c.csv", {.unit = LengthUnit::kMetre}); },
      ThrowsMessage<Error>(HasSubstr("c.csv: --unit m conflicts with the header 'x_mm'")));
  EXPECT_THAT([] { ParseTextCloud("x_mm,y_m,z_mm\n1,2,3\n", "d.csv"); },
              ThrowsMessage<Error>(
                  HasSubstr("d.csv: header columns 'x_mm' and 'y_m' give different units")));
  EXPECT_THAT([] { ParseTextCloud("x_in,y_in,z_in\n1,2,3\n", "e.csv"); },
              ThrowsMessage<Error>(HasSubstr("e.csv: header 'x_in' gives the unit 'in'")));
  // A suffix that is no unit is not one.
  EXPECT_EQ(ParseTextCloud("x_world,y_world,z_world\n1,2,3\n", "w.csv").unit_source, "default");
}

TEST_F(CloudIoTest, TextAcceptsABomAndExplainsADecimalComma) {
  const PointCloud bom = ParseTextCloud("\xEF\xBB\xBFx,y,z\n1,2,3\n", "bom.csv");
  ASSERT_EQ(bom.points_mm.cols(), 1);
  EXPECT_DOUBLE_EQ(bom.points_mm(0, 0), 1.0);
  EXPECT_THAT([] { ParseTextCloud("x;y;z\n1,5;2;3\n", "de.csv"); },
              ThrowsMessage<Error>(HasSubstr("de.csv:2: field 1 (x) '1,5' has a decimal comma")));
  EXPECT_THAT([] { ParseTextCloud("1\t2,5\t3\n", "tab.txt"); },
              ThrowsMessage<Error>(HasSubstr("'2,5' has a decimal comma")));
  EXPECT_THAT([] { ParseTextCloud("x,y,z\n1,2,3\nnan,2,3\n", "nan.csv"); },
              ThrowsMessage<Error>(HasSubstr(
                  "nan.csv:3: non-finite value (NaN or Inf) (skip_non_finite / --skip-nan")));
}

}  // namespace atc::eval
