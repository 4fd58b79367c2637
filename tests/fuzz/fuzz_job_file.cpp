// A spool job file, read as Spool::process and Daemon::validate_job read it: strict JSON, the job
// schema, then the paths resolved against incoming/ and kept inside the allowed roots.
#include "thermoform/base/strict_json.hpp"
#include "thermoform/protocol/job_spec.hpp"
#include "thermoform/protocol/jsonrpc.hpp"

#include "fuzz_support.hpp"

using namespace thermoform;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  static const std::filesystem::path incoming = "/var/spool/thermoform/incoming";
  static const std::vector<std::filesystem::path> roots = {"/var/spool/thermoform", "/srv/models"};
  fuzz::expect_clean<base::JsonError, protocol::RpcError>([&] {
    const auto document = base::parse_json_text(fuzz::as_text(data, size), "job.json");
    const auto spec = protocol::parse_job_spec(document);
    const auto resolved = protocol::resolve_job_paths(spec, incoming, roots);
    // What the daemon stores must read back as the same job.
    (void)protocol::parse_job_spec(protocol::to_json(resolved));
  });
  return 0;
}
