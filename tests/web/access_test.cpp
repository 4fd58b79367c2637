// The pure rules of thermoform-web: loopback, tokens, origins, names and the output table.
#include "thermoform/web/access.hpp"

#include <fstream>

#include <gtest/gtest.h>

#include "thermoform/web/files.hpp"

#include "support/web_rig.hpp"

using namespace thermoform::web;

TEST(Access, LoopbackAddresses)
{
  EXPECT_TRUE(is_loopback("127.0.0.1"));
  EXPECT_TRUE(is_loopback("127.3.2.1"));
  EXPECT_TRUE(is_loopback("::1"));
  EXPECT_TRUE(is_loopback("localhost"));
  EXPECT_FALSE(is_loopback("0.0.0.0"));
  EXPECT_FALSE(is_loopback("::"));
  EXPECT_FALSE(is_loopback("192.168.1.10"));
  EXPECT_FALSE(is_loopback("128.0.0.1"));
}

TEST(Access, TokenFromHeaderCookieOrQuery)
{
  EXPECT_EQ(presented_token("Bearer abc", "", "/"), "abc");
  EXPECT_EQ(presented_token("", "a=1; thermoform_token=xyz; b=2", "/"), "xyz");
  EXPECT_EQ(presented_token("", "", "/?x=1&token=q1"), "q1");
  EXPECT_FALSE(presented_token("Basic abc", "other=1", "/index.html?tok=1"));
  EXPECT_TRUE(token_matches("secret-token-123", "secret-token-123"));
  EXPECT_FALSE(token_matches("secret-token-123", "secret-token-124"));
  EXPECT_FALSE(token_matches("secret-token-123", "secret-token-1234"));
  EXPECT_FALSE(token_matches("", ""));
}

TEST(Access, OriginMustBeThePagesOwnOrListed)
{
  EXPECT_TRUE(origin_allowed("http://10.0.0.5:8080", "10.0.0.5:8080", {}));
  EXPECT_TRUE(origin_allowed("https://10.0.0.5:8080", "10.0.0.5:8080", {}));
  EXPECT_FALSE(origin_allowed("http://evil.example", "10.0.0.5:8080", {}));
  EXPECT_FALSE(origin_allowed("http://10.0.0.5:8081", "10.0.0.5:8080", {}));
  EXPECT_FALSE(origin_allowed("", "10.0.0.5:8080", {}));
  EXPECT_FALSE(origin_allowed("null", "10.0.0.5:8080", {}));
  EXPECT_TRUE(origin_allowed("http://panel.local", "10.0.0.5:8080", {"http://panel.local"}));
}

TEST(Access, GeneratedTokensAreLongAndDiffer)
{
  const auto a = generate_token();
  const auto b = generate_token();
  EXPECT_EQ(a.size(), 64U);
  EXPECT_NE(a, b);
}

TEST(Access, TokenFileMustHoldALongPrintableToken)
{
  const auto dir = thermoform::web::testing::make_test_dir("tokenfile");
  std::ofstream(dir / "good") << "0123456789abcdef0123\n";
  std::ofstream(dir / "short") << "abc\n";
  std::ofstream(dir / "space") << "0123456789 abcdef0123\n";
  EXPECT_EQ(read_token_file((dir / "good").string()), "0123456789abcdef0123");
  EXPECT_THROW((void)read_token_file((dir / "short").string()), std::runtime_error);
  EXPECT_THROW((void)read_token_file((dir / "space").string()), std::runtime_error);
  EXPECT_THROW((void)read_token_file((dir / "missing").string()), std::runtime_error);
  std::filesystem::remove_all(dir);
}

TEST(Access, NonLoopbackListenNeedsAToken)
{
  WebOptions options;
  options.socket = "/tmp/x.sock";
  options.listen_host = "0.0.0.0";
  EXPECT_THROW(validate_options(options), std::runtime_error);
  options.token = "0123456789abcdef";
  EXPECT_NO_THROW(validate_options(options));
  options.upload_dir = "relative/dir";
  EXPECT_THROW(validate_options(options), std::runtime_error);
}

TEST(Files, UploadNames)
{
  EXPECT_FALSE(upload_name_problem("tile.obj"));
  EXPECT_FALSE(upload_name_problem("My_Part-2.STL"));
  EXPECT_FALSE(upload_name_problem("texture.png"));
  EXPECT_FALSE(upload_name_problem("cone.glb"));
  EXPECT_FALSE(upload_name_problem("part.3mf"));
  EXPECT_TRUE(upload_name_problem("scene.gltf")) << "its buffers and images would be missing";
  EXPECT_TRUE(upload_name_problem("../etc/passwd.stl"));
  EXPECT_TRUE(upload_name_problem("a/b.stl"));
  EXPECT_TRUE(upload_name_problem(".hidden.stl"));
  EXPECT_TRUE(upload_name_problem("run.sh"));
  EXPECT_TRUE(upload_name_problem("%2e%2e.stl"));
  EXPECT_TRUE(upload_name_problem(".stl"));
  EXPECT_TRUE(upload_name_problem(""));
  EXPECT_TRUE(upload_name_problem(std::string(97, 'a') + ".stl"));
}

TEST(Files, OnlyOutputsTheJobListsAreFiles)
{
  const auto dir = thermoform::web::testing::make_test_dir("outputs");
  std::ofstream(dir / "pattern.pdf") << "%PDF";
  nlohmann::json job{{"id", "j1"}};
  job["outputs"] = {{"pattern_pdf", (dir / "pattern.pdf").string()},
                    {"gone", (dir / "missing.pdf").string()},
                    {"relative", "pattern.pdf"},
                    {"folder", dir.string()}};
  EXPECT_EQ(job_output_file(job, "pattern_pdf"), dir / "pattern.pdf");
  EXPECT_FALSE(job_output_file(job, "gone"));
  EXPECT_FALSE(job_output_file(job, "relative"));
  EXPECT_FALSE(job_output_file(job, "folder"));
  EXPECT_FALSE(job_output_file(job, "vented_model"));
  EXPECT_FALSE(job_output_file(nlohmann::json{{"id", "j1"}}, "pattern_pdf"));
  std::filesystem::remove_all(dir);
}

TEST(Files, StaticTableHoldsThePageAndThreeFilesOnly)
{
  const auto dir = thermoform::web::testing::make_test_dir("static");
  const StaticFiles files(dir / "page", dir / "three");
  ASSERT_NE(files.find("/"), nullptr);
  EXPECT_EQ(*files.find("/"), dir / "page/index.html");
  EXPECT_NE(files.find("/app.js"), nullptr);
  EXPECT_NE(files.find("/three/build/three.module.js"), nullptr);
  EXPECT_TRUE(files.has_three());
  EXPECT_EQ(files.find("/three/build/secret.txt"), nullptr);
  EXPECT_EQ(files.find("/../page/index.html"), nullptr);
  EXPECT_EQ(files.find("/index.html/"), nullptr);
  EXPECT_THROW(StaticFiles(dir / "three", ""), std::runtime_error);
  std::filesystem::remove_all(dir);
}

TEST(Files, QueryValuesAndWords)
{
  EXPECT_EQ(query_value("/api/upload?name=a.stl", "name"), "a.stl");
  EXPECT_EQ(query_value("/x?a=1&name=b&c=2", "name"), "b");
  EXPECT_FALSE(query_value("/x?names=b", "name"));
  EXPECT_FALSE(query_value("/x", "name"));
  EXPECT_TRUE(is_plain_word("j12"));
  EXPECT_TRUE(is_plain_word("pattern_pdf"));
  EXPECT_FALSE(is_plain_word(".."));
  EXPECT_FALSE(is_plain_word("a/b"));
  EXPECT_FALSE(is_plain_word(""));
}
