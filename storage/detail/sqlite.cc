#include "storage/detail/sqlite.h"

#include <unistd.h>

#include <bit>
#include <cstdio>
#include <cstring>

namespace gaitopt::storage::detail {

static_assert(std::endian::native == std::endian::little, "trace blobs are stored little-endian");

// The Status kind of an SQLite result code: a damaged file is Corruption, a busy or locked database is
// Unavailable (another connection holds it; retrying may help), a constraint is a failed precondition,
// everything else (full disk, permissions, I/O) an IOError.
Status SqliteStatus(int rc, std::string message) {
  switch (rc & 0xff) {
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB: return Status::Corruption(std::move(message));
    case SQLITE_BUSY:
    case SQLITE_LOCKED: return Status::Unavailable(std::move(message));
    case SQLITE_CONSTRAINT: return Status::FailedPrecondition(std::move(message));
    default: return Status::IOError(std::move(message));
  }
}

namespace {

// path as the file: URI SQLite parses (the characters a URI gives a meaning to, escaped).
std::string FileUri(const std::string& path, const char* query) {
  std::string uri = "file:";
  for (const char c : path) {
    if (c == '%' || c == '?' || c == '#') {
      char escaped[4];
      std::snprintf(escaped, sizeof escaped, "%%%02X", static_cast<unsigned char>(c));
      uri += escaped;
    } else {
      uri += c;
    }
  }
  return uri + query;
}

bool Exists(const std::string& path) { return ::access(path.c_str(), F_OK) == 0; }

}  // namespace

Result<std::unique_ptr<Database>> Database::Open(const std::string& path, OpenMode mode) {
  sqlite3* db = nullptr;
  int flags = mode == OpenMode::kReadOnly ? SQLITE_OPEN_READONLY : (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  std::string name = path;
  // A reader of a file no writer has open (no -wal beside it) opens it immutable: SQLite then creates no
  // -wal or -shm files, and the file may sit on a read-only file system. With a -wal present a server may
  // be writing, and the reader shares its WAL index as usual (the files exist already).
  if (mode == OpenMode::kReadOnly && path != ":memory:" && Exists(path) && !Exists(path + "-wal")) {
    name = FileUri(path, "?mode=ro&immutable=1");
    flags |= SQLITE_OPEN_URI;
  }
  const int rc = sqlite3_open_v2(name.c_str(), &db, flags | SQLITE_OPEN_FULLMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    std::string message = "cannot open database " + path + ": " + (db ? sqlite3_errmsg(db) : sqlite3_errstr(rc));
    sqlite3_close(db);
    return SqliteStatus(rc, message);
  }
  sqlite3_busy_timeout(db, 5000);
  return std::unique_ptr<Database>(new Database(db, path));
}

Database::~Database() {
  cache_.clear();  // finalize statements before closing
  sqlite3_close_v2(db_);
}

Result<Statement*> Database::Cached(const std::string& sql) {
  auto found = cache_.find(sql);
  if (found == cache_.end()) {
    Result<Statement> prepared = Prepare(sql);
    if (!prepared.ok()) return prepared.status();
    found = cache_.emplace(sql, std::make_unique<Statement>(std::move(prepared).value())).first;
  }
  found->second->Reset();
  return found->second.get();
}

Status Database::Exec(const std::string& sql) {
  char* error = nullptr;
  if (const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error); rc != SQLITE_OK) {
    std::string message = error ? error : "unknown error";
    sqlite3_free(error);
    return SqliteStatus(rc, "database " + path_ + ": " + message);
  }
  return Status::Ok();
}

Result<Statement> Database::Prepare(const std::string& sql) {
  sqlite3_stmt* stmt = nullptr;
  if (const int rc = sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt, nullptr); rc != SQLITE_OK)
    return SqliteStatus(rc, "database " + path_ + ": cannot prepare statement: " + LastError());
  return Statement(stmt, db_);
}

std::int64_t Database::LastInsertRowId() const { return sqlite3_last_insert_rowid(db_); }
int Database::Changes() const { return sqlite3_changes(db_); }
std::string Database::LastError() const { return sqlite3_errmsg(db_); }

Statement::~Statement() {
  if (stmt_ != nullptr) sqlite3_finalize(stmt_);
}

Statement& Statement::Bind(int index, std::int64_t value) {
  sqlite3_bind_int64(stmt_, index, value);
  return *this;
}
Statement& Statement::Bind(int index, double value) {
  sqlite3_bind_double(stmt_, index, value);
  return *this;
}
Statement& Statement::Bind(int index, std::string_view value) {
  sqlite3_bind_text(stmt_, index, value.data(), static_cast<int>(value.size()), SQLITE_TRANSIENT);
  return *this;
}
Statement& Statement::Bind(int index, const std::optional<double>& value) {
  if (value) return Bind(index, *value);
  return BindNull(index);
}
Statement& Statement::Bind(int index, const std::optional<std::int64_t>& value) {
  if (value) return Bind(index, *value);
  return BindNull(index);
}
Statement& Statement::BindBlob(int index, const void* data, std::size_t bytes) {
  sqlite3_bind_blob64(stmt_, index, data, bytes, SQLITE_TRANSIENT);
  return *this;
}
Statement& Statement::BindNull(int index) {
  sqlite3_bind_null(stmt_, index);
  return *this;
}

Result<bool> Statement::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  return SqliteStatus(rc, std::string("database: ") + sqlite3_errmsg(db_));
}

Status Statement::Run() {
  Result<bool> stepped = Step();
  while (stepped.ok() && *stepped) stepped = Step();
  Reset();
  return stepped.status();
}

void Statement::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

std::int64_t Statement::Int(int column) const { return sqlite3_column_int64(stmt_, column); }
double Statement::Double(int column) const { return sqlite3_column_double(stmt_, column); }
bool Statement::IsNull(int column) const { return sqlite3_column_type(stmt_, column) == SQLITE_NULL; }
std::optional<double> Statement::OptionalDouble(int column) const {
  if (IsNull(column)) return std::nullopt;
  return Double(column);
}
std::optional<std::int64_t> Statement::OptionalInt(int column) const {
  if (IsNull(column)) return std::nullopt;
  return Int(column);
}
std::string Statement::Text(int column) const {
  const unsigned char* text = sqlite3_column_text(stmt_, column);
  return text == nullptr ? std::string() : std::string(reinterpret_cast<const char*>(text));
}
std::string Statement::Blob(int column) const {
  const void* blob = sqlite3_column_blob(stmt_, column);
  const int bytes = sqlite3_column_bytes(stmt_, column);
  return blob == nullptr ? std::string() : std::string(static_cast<const char*>(blob), static_cast<std::size_t>(bytes));
}

std::vector<double> Statement::Doubles(int column) const {
  const void* blob = sqlite3_column_blob(stmt_, column);
  const int bytes = sqlite3_column_bytes(stmt_, column);
  std::vector<double> values(static_cast<std::size_t>(bytes) / sizeof(double));
  if (blob != nullptr && !values.empty()) std::memcpy(values.data(), blob, values.size() * sizeof(double));
  return values;
}

namespace {

Status BeginTransaction(Database* db, int depth, const std::string& savepoint) {
  if (depth == 1) return db->Exec("BEGIN IMMEDIATE");
  if (sqlite3_get_autocommit(db->handle()) != 0)
    return Status::Unavailable("the enclosing transaction was rolled back by an earlier error");
  return db->Exec("SAVEPOINT " + savepoint);
}

}  // namespace

Transaction::Transaction(Database* db)
    : db_(db),
      depth_(db->transaction_depth_ + 1),
      begun_(BeginTransaction(db, depth_, SavepointName())) {
  if (begun_.ok()) db->transaction_depth_ = depth_;
}

Transaction::~Transaction() {
  if (!begun_.ok()) return;
  if (!done_) {
    if (depth_ == 1)
      (void)db_->Exec("ROLLBACK");
    else if (sqlite3_get_autocommit(db_->handle()) == 0)
      (void)db_->Exec("ROLLBACK TO " + SavepointName() + "; RELEASE " + SavepointName());
  }
  db_->transaction_depth_ = depth_ - 1;
}

Status Transaction::Commit() {
  if (!begun_.ok()) return begun_;
  if (done_) return Status::Ok();
  if (sqlite3_get_autocommit(db_->handle()) != 0)
    return Status::Unavailable(depth_ > 1 ? "the enclosing transaction was rolled back by an earlier error"
                                          : "the transaction was rolled back by an error inside it");
  Status status = db_->Exec(depth_ == 1 ? std::string("COMMIT") : "RELEASE " + SavepointName());
  if (status.ok()) done_ = true;
  return status;
}

std::string EncodeDoubles(const std::vector<double>& values) {
  std::string bytes(values.size() * sizeof(double), '\0');
  if (!values.empty()) std::memcpy(bytes.data(), values.data(), bytes.size());
  return bytes;
}

}  // namespace gaitopt::storage::detail

namespace gaitopt::storage::detail {

Status ConfigureConnection(Database* db, bool read_only) {
  if (read_only) return db->Exec("PRAGMA foreign_keys=ON; PRAGMA query_only=ON;");
  // WAL lets the command line read while the server writes; FULL makes each committed trial state change
  // durable across power loss, not only process death.
  return db->Exec("PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL; PRAGMA foreign_keys=ON;");
}

Result<int> ApplyMigrations(Database* db, const char* const* migrations, int count, bool read_only) {
  Result<Statement> version_query = db->Prepare("PRAGMA user_version");
  if (!version_query.ok()) return version_query.status();
  Result<bool> row = version_query->Step();
  if (!row.ok()) return row.status();
  int version = static_cast<int>(version_query->Int(0));
  if (version > count)
    return Status::FailedPrecondition("database " + db->path() + " has schema version " + std::to_string(version) +
                         ", newer than this gaitopt understands (" + std::to_string(count) + ")");
  if (read_only) {
    if (version < count)
      return Status::FailedPrecondition("database " + db->path() + " has schema version " + std::to_string(version) +
                           "; open it once with gaitopt-server to migrate it to " + std::to_string(count));
    return version;
  }
  for (; version < count; ++version) {
    Transaction transaction(db);
    if (!transaction.begun().ok()) return transaction.begun();
    Status applied = db->Exec(migrations[version]);
    if (!applied.ok()) return applied;
    applied = db->Exec("PRAGMA user_version=" + std::to_string(version + 1));
    if (!applied.ok()) return applied;
    if (Status committed = transaction.Commit(); !committed.ok()) return committed;
  }
  return version;
}

}  // namespace gaitopt::storage::detail
