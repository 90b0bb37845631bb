#include "storage/server_store.h"

#include <algorithm>
#include <filesystem>
#include <iterator>

#include "storage/detail/rows.h"
#include "storage/detail/schema.h"
#include "storage/detail/sqlite.h"

namespace gaitopt::storage {

using detail::Database;
using detail::Statement;

namespace {

// Files up to this size get PRAGMA integrity_check on open, larger ones PRAGMA quick_check.
constexpr std::uintmax_t kFullCheckBytes = 64u << 20;

}  // namespace

const char* TrialSourceName(TrialSource source) {
  switch (source) {
    case TrialSource::kOptimizer: return "optimizer";
    case TrialSource::kEnqueued: return "enqueued";
    case TrialSource::kManual: return "manual";
  }
  return "optimizer";
}

const char* TrialStateName(TrialState state) {
  switch (state) {
    case TrialState::kIssued: return "issued";
    case TrialState::kCompleted: return "completed";
    case TrialState::kFailed: return "failed";
    case TrialState::kAbandoned: return "abandoned";
  }
  return "issued";
}

const char* StudyStateName(StudyState state) { return state == StudyState::kCompleted ? "completed" : "running"; }

ServerStore::ServerStore(std::unique_ptr<Database> db) : db_(std::move(db)) {}
ServerStore::~ServerStore() = default;

Result<std::unique_ptr<ServerStore>> ServerStore::Open(const std::string& path, OpenMode mode) {
  Result<std::unique_ptr<Database>> db = Database::Open(path, mode);
  if (!db.ok()) return db.status();
  std::unique_ptr<ServerStore> store(new ServerStore(std::move(db).value()));
  const bool read_only = mode == OpenMode::kReadOnly;
  // Damage can show as early as reading the schema (when it spans more than the first page).
  const auto damaged = [&path](const Status& status) {
    return status.code() == StatusCode::kCorruption ? Status::Corruption("database " + path + " is damaged: " +
                                                                         status.message())
                                                    : status;
  };
  if (Status configured = detail::ConfigureConnection(store->db_.get(), read_only); !configured.ok())
    return damaged(configured);
  Result<int> version = detail::ApplyMigrations(store->db_.get(), detail::kServerMigrations,
                                                static_cast<int>(std::size(detail::kServerMigrations)), read_only);
  if (!version.ok()) return damaged(version.status());
  store->schema_version_ = *version;
  if (!read_only) {
    // A damaged file is refused rather than served: what the server would write into it could be lost too.
    // A small file gets the full integrity check (indices too); a large one the quick check, which reads
    // every page but skips the index cross-checks that make integrity_check slow.
    std::error_code size_error;
    const std::uintmax_t bytes = std::filesystem::file_size(path, size_error);
    const bool small = !size_error && bytes <= kFullCheckBytes;
    Result<std::string> check = small ? store->IntegrityCheck() : store->QuickCheck();
    if (!check.ok()) return check.status().code() == StatusCode::kCorruption
                                ? check.status().Prefixed("database " + path + " is damaged: ")
                                : check.status();
    std::string problems = check->substr(0, 300);
    std::replace(problems.begin(), problems.end(), '\n', ' ');
    if (*check != "ok")
      return Status::Corruption("database " + path + " is damaged (" + problems +
                                "); restore it from a backup, or move it aside to start a new one");
  }
  return store;
}

namespace {

// The lines a check pragma reports, joined by separator ("ok" when it finds nothing).
Result<std::string> CheckReport(detail::Database* db, const char* pragma, const char* separator) {
  Result<Statement> query = db->Prepare(pragma);
  if (!query.ok()) return query.status();
  Result<std::vector<std::string>> lines =
      detail::QueryAll(&*query, [](const Statement& row) -> Result<std::string> { return row.Text(0); });
  if (!lines.ok()) return lines.status();
  std::string report;
  for (const std::string& line : *lines) report += (report.empty() ? "" : separator) + line;
  return report;
}

}  // namespace

Result<std::int64_t> ServerStore::CapPages(std::int64_t pages) {
  Result<Statement> query =
      db_->Prepare("PRAGMA max_page_count = " + std::to_string(pages > 0 ? pages : std::int64_t{4294967294}));
  if (!query.ok()) return query.status();
  Result<std::optional<std::int64_t>> cap =
      detail::QueryOne(&*query, [](const Statement& row) -> Result<std::int64_t> { return row.Int(0); });
  if (!cap.ok()) return cap.status();
  return cap->value_or(0);
}

Result<std::int64_t> ServerStore::DataVersion() {
  Result<Statement> query = db_->Prepare("PRAGMA data_version");
  if (!query.ok()) return query.status();
  Result<std::optional<std::int64_t>> version =
      detail::QueryOne(&*query, [](const Statement& row) -> Result<std::int64_t> { return row.Int(0); });
  if (!version.ok()) return version.status();
  return version->value_or(0);
}

ServerStore::Batch::Batch(ServerStore* store) : transaction_(std::make_unique<detail::Transaction>(store->db_.get())) {}

ServerStore::Batch::~Batch() = default;

const Status& ServerStore::Batch::begun() const { return transaction_->begun(); }

Status ServerStore::Batch::Commit() { return transaction_->Commit(); }

Result<std::string> ServerStore::QuickCheck() { return CheckReport(db_.get(), "PRAGMA quick_check", "; "); }

Result<std::string> ServerStore::IntegrityCheck() { return CheckReport(db_.get(), "PRAGMA integrity_check", "\n"); }

}  // namespace gaitopt::storage
