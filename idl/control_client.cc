#include "idl/control_client.h"
#include "gait/json_text.h"

#include <chrono>
#include <cstdio>
#include <limits>
#include <random>

#include <unistd.h>

#include <thread>

namespace gaitopt::wire {
namespace {

// How long a request waits for its reply before it is first sent again (ControlClient::Exchange).
constexpr std::chrono::milliseconds kResendInterval{1000};

}  // namespace

std::string DefaultClientId(const std::string& prefix) {
  char host[256] = {};
  gethostname(host, sizeof(host) - 1);
  // A random part as well: a pid is reused, and the server remembers its last reply to each client id.
  std::random_device random;
  char nonce[9];
  std::snprintf(nonce, sizeof(nonce), "%08x", static_cast<unsigned>(random()));
  return prefix + "-" + host + "-" + std::to_string(getpid()) + "-" + nonce;
}

ControlClient::ControlClient(const Participant& participant, std::string client_id)
    : participant_(participant),
      domain_id_(participant.domain_id()),
      client_id_(std::move(client_id)),
      reader_(participant),
      waitset_(participant) {
  waitset_.Attach(reader_.condition());
}

template <typename Msg>
Result<Writer<Msg>*> ControlClient::WriterFor(std::unique_ptr<Writer<Msg>>* writer, const char* topic) {
  if (*writer) return writer->get();
  try {
    *writer = std::make_unique<Writer<Msg>>(participant_);
  } catch (const DdsError& error) {
    return Status::PermissionDenied(std::string("cannot publish on ") + topic + " (" + error.what() +
                                    "); with DDS Security, this identity's permissions do not allow it");
  }
  return writer->get();
}

Result<nlohmann::json> ControlClient::Ask(const std::string& verb, const nlohmann::json& body,
                                          std::chrono::milliseconds timeout) {
  if (IsQueryVerb(verb)) {
    Result<Writer<QueryRequestMsg>*> writer = WriterFor(&query_writer_, "gaitopt/query_request");
    if (!writer.ok()) return writer.status();
    QueryRequestMsg request;
    static_cast<ControlRequestMsg&>(request) = {client_id_, next_request_id_++, verb, body.dump()};
    return Exchange(**writer, request, timeout);
  }
  Result<Writer<ControlRequestMsg>*> writer = WriterFor(&admin_writer_, "gaitopt/admin_request");
  if (!writer.ok()) return writer.status();
  return Exchange(**writer, ControlRequestMsg{client_id_, next_request_id_++, verb, body.dump()}, timeout);
}

template <typename Msg>
Result<nlohmann::json> ControlClient::Exchange(Writer<Msg>& writer, const Msg& request,
                                               std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  const std::string seconds = std::to_string(timeout.count() / 1000);
  // Replies are volatile: wait until the server's reply writer matches our reader before asking.
  while (writer.MatchedReaders() < 1 || reader_.MatchedWriters() < 1) {
    if (std::chrono::steady_clock::now() >= deadline)
      return Status::Unavailable("no gaitopt-server answered on DDS domain " + std::to_string(domain_id_) + " within " +
                           seconds + " s (start one, or read a database file with --db PATH)");
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (Status written = writer.Write(request); !written.ok()) return written;
  // Seeing the server's reply writer does not mean it has seen our reader yet (discovery is not
  // symmetric): a reply sent before then is lost. So the request goes again, with the same id, after
  // kResendInterval without a reply and then after twice as long each time (a large reply still on its way
  // is not asked for again and again); the server answers a repeated change from its memory instead of
  // making it twice, and a query is simply answered again.
  auto interval = kResendInterval;
  auto resend_at = std::chrono::steady_clock::now() + interval;
  while (std::chrono::steady_clock::now() < deadline) {
    if (std::chrono::steady_clock::now() >= resend_at) {
      if (Status written = writer.Write(request); !written.ok()) return written;
      interval *= 2;
      resend_at = std::chrono::steady_clock::now() + interval;
    }
    waitset_.Wait(std::chrono::milliseconds(100));
    Result<std::vector<Received<ControlReplyMsg>>> replies = reader_.Take();
    if (!replies.ok()) return replies.status();
    for (const auto& reply : *replies) {
      if (!reply.valid_data || reply.msg.client_id != client_id_ || reply.msg.request_id != request.request_id)
        continue;
      if (!reply.msg.ok) return Status::WithCode(StatusCodeFromName(reply.msg.error_code), reply.msg.error);
      // A reply (a whole study's trials) can be far larger than any input document.
      Result<nlohmann::json> answer = ParseJsonText(reply.msg.body_json, std::numeric_limits<std::size_t>::max());
      if (!answer.ok()) return Status::Internal("the server sent a reply that is " + answer.message());
      return answer;
    }
  }
  return Status::Unavailable("gaitopt-server did not answer '" + request.verb + "' within " + seconds + " s");
}

}  // namespace gaitopt::wire
