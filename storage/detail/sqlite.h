// Thin RAII wrappers over the SQLite C API: a connection, prepared statements with typed binding, a
// transaction guard, and the query helpers every store uses. Internal to storage/ (the only code that speaks
// SQL): no header outside storage/detail/ includes this one, so sqlite3.h stays out of the programs.
// Errors are Status values carrying SQLite's message, with the code SqliteStatus gives SQLite's result.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <unordered_map>
#include <vector>

#include "gait/status.h"
#include "storage/open_mode.h"

namespace gaitopt::storage::detail {

class Statement;

class Database {
 public:
  // Opens (creating when kReadWrite) the file at path; ":memory:" gives a private in-memory database.
  static Result<std::unique_ptr<Database>> Open(const std::string& path, OpenMode mode);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Runs one or more statements without results.
  Status Exec(const std::string& sql);
  // Prepares a statement; it must not outlive this Database.
  Result<Statement> Prepare(const std::string& sql);
  // A statement prepared once and kept for the connection's life, reset and ready to bind. The pointer
  // stays valid until the Database is destroyed; one user at a time.
  Result<Statement*> Cached(const std::string& sql);
  // Cached(sql) with args bound to parameters 1, 2, ... in order.
  template <typename... Args>
  Result<Statement*> Bound(const std::string& sql, const Args&... args);
  // Runs a cached statement without rows, with args bound in order.
  template <typename... Args>
  Status Run(const std::string& sql, const Args&... args);
  // Rows changed by the last statement that changed any.
  int Changes() const;
  std::int64_t LastInsertRowId() const;
  sqlite3* handle() const { return db_; }
  const std::string& path() const { return path_; }
  std::string LastError() const;

 private:
  friend class Transaction;
  Database(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  sqlite3* db_;
  std::string path_;
  int transaction_depth_ = 0;  // open Transactions on this connection, outermost = 1
  std::unordered_map<std::string, std::unique_ptr<Statement>> cache_;
};

// A blob parameter: bytes bound without copying them first.
struct BlobView {
  const void* data;
  std::size_t bytes;
};

// A prepared statement. Bind parameters are 1-based, as in SQLite.
class Statement {
 public:
  Statement(Statement&& other) noexcept : stmt_(other.stmt_), db_(other.db_) { other.stmt_ = nullptr; }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  ~Statement();

  Statement& Bind(int index, std::int64_t value);
  Statement& Bind(int index, int value) { return Bind(index, static_cast<std::int64_t>(value)); }
  Statement& Bind(int index, std::uint64_t value) { return Bind(index, static_cast<std::int64_t>(value)); }
  Statement& Bind(int index, bool value) { return Bind(index, static_cast<std::int64_t>(value ? 1 : 0)); }
  Statement& Bind(int index, double value);
  Statement& Bind(int index, std::string_view value);
  Statement& Bind(int index, const std::string& value) { return Bind(index, std::string_view(value)); }
  Statement& Bind(int index, const char* value) { return Bind(index, std::string_view(value)); }
  Statement& Bind(int index, const std::optional<double>& value);
  Statement& Bind(int index, const std::optional<std::int64_t>& value);
  Statement& Bind(int index, const BlobView& blob) { return BindBlob(index, blob.data, blob.bytes); }
  Statement& BindBlob(int index, const void* data, std::size_t bytes);
  Statement& BindNull(int index);

  // Advances: true when a row is available, false when done; Status on error.
  Result<bool> Step();
  // Steps to completion (for statements without rows) and resets.
  Status Run();
  void Reset();

  std::int64_t Int(int column) const;
  double Double(int column) const;
  std::optional<double> OptionalDouble(int column) const;
  std::optional<std::int64_t> OptionalInt(int column) const;
  std::string Text(int column) const;
  std::vector<double> Doubles(int column) const;  // a blob of little-endian doubles
  std::string Blob(int column) const;
  bool IsNull(int column) const;

 private:
  friend class Database;
  Statement(sqlite3_stmt* stmt, sqlite3* db) : stmt_(stmt), db_(db) {}
  sqlite3_stmt* stmt_;
  sqlite3* db_;
};

// BEGIN IMMEDIATE on construction; ROLLBACK on destruction unless Commit() succeeded. Inside another
// Transaction on the same connection it is a SAVEPOINT instead: Commit releases it into the enclosing
// transaction (nothing is durable until the outermost commits) and destruction without Commit undoes
// only its own changes. When SQLite has already rolled the enclosing transaction back (it may after a
// full disk or an I/O error), a nested one does not begin: Unavailable, so that nothing runs outside
// the transaction its caller expects.
class Transaction {
 public:
  explicit Transaction(Database* db);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  const Status& begun() const { return begun_; }
  Status Commit();

 private:
  std::string SavepointName() const { return "nested_" + std::to_string(depth_); }
  Database* db_;
  int depth_;
  Status begun_;
  bool done_ = false;
};

// A failed Status of the kind SQLite's result code rc names (Corruption, Unavailable, IOError, ...).
Status SqliteStatus(int rc, std::string message);

// Resets a statement when the scope ends, on every path out of it.
class ResetOnExit {
 public:
  explicit ResetOnExit(Statement* statement) : statement_(statement) {}
  ~ResetOnExit() { statement_->Reset(); }
  ResetOnExit(const ResetOnExit&) = delete;
  ResetOnExit& operator=(const ResetOnExit&) = delete;

 private:
  Statement* statement_;
};

// The row type a decoder `Result<T> read(const Statement&)` gives.
template <typename Read>
using RowOf = typename std::invoke_result_t<Read, const Statement&>::value_type;

// Steps a bound statement once: its first row decoded by read, or nullopt. A row read refuses (e.g. as
// Corruption) fails the query. The statement is reset afterwards.
template <typename Read>
Result<std::optional<RowOf<Read>>> QueryOne(Statement* statement, Read read) {
  ResetOnExit reset(statement);
  Result<bool> row = statement->Step();
  if (!row.ok()) return row.status();
  if (!*row) return std::optional<RowOf<Read>>();
  Result<RowOf<Read>> decoded = read(static_cast<const Statement&>(*statement));
  if (!decoded.ok()) return decoded.status();
  return std::optional<RowOf<Read>>(std::move(decoded).value());
}

// Steps a bound statement to its end, decoding every row with read. The statement is reset afterwards.
template <typename Read>
Result<std::vector<RowOf<Read>>> QueryAll(Statement* statement, Read read) {
  ResetOnExit reset(statement);
  std::vector<RowOf<Read>> rows;
  Result<bool> row = statement->Step();
  for (; row.ok() && *row; row = statement->Step()) {
    Result<RowOf<Read>> decoded = read(static_cast<const Statement&>(*statement));
    if (!decoded.ok()) return decoded.status();
    rows.push_back(std::move(decoded).value());
  }
  if (!row.ok()) return row.status();
  return rows;
}

template <typename... Args>
Result<Statement*> Database::Bound(const std::string& sql, const Args&... args) {
  Result<Statement*> statement = Cached(sql);
  if (!statement.ok()) return statement;
  int index = 0;
  ((*statement)->Bind(++index, args), ...);
  return statement;
}

template <typename... Args>
Status Database::Run(const std::string& sql, const Args&... args) {
  Result<Statement*> statement = Bound(sql, args...);
  if (!statement.ok()) return statement.status();
  return (*statement)->Run();
}

// Encodes doubles as a little-endian blob (the on-disk trace format).
std::string EncodeDoubles(const std::vector<double>& values);

}  // namespace gaitopt::storage::detail

namespace gaitopt::storage::detail {

// Brings the database to user_version `count` by running migrations[v] for each v from the current
// version, each in its own transaction. Read-only databases are only checked. Returns the version.
Result<int> ApplyMigrations(Database* db, const char* const* migrations, int count, bool read_only);

// Sets the connection pragmas every gaitopt database uses: WAL, synchronous=FULL, foreign keys.
Status ConfigureConnection(Database* db, bool read_only);

}  // namespace gaitopt::storage::detail
