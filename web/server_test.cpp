// The HTTP server over real loopback sockets, with a fake handler (no storage).
#include "web/server.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <functional>
#include <future>
#include <thread>

#include "web/client.hpp"

namespace fogrig::web {
namespace {

using namespace std::chrono_literals;

Response echo(const Request& req) {
  return Response::json({{"method", req.method},
                         {"path", req.path},
                         {"body_size", req.body.size()},
                         {"q", req.query.get_or("q", "")}});
}

bool eventually_true(const std::function<bool()>& ok, std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (ok()) return true;
    std::this_thread::sleep_for(10ms);
  }
  return ok();
}

HttpClient client_for(const Server& s, std::chrono::milliseconds timeout = 5s) {
  return HttpClient("127.0.0.1", s.port(), timeout);
}

TEST(Server, BindsAFreePortAndAnswers) {
  Server server(echo);
  ASSERT_NE(server.port(), 0);
  EXPECT_EQ(server.url(), "http://127.0.0.1:" + std::to_string(server.port()));
  auto c = client_for(server);
  const auto r = c.get("/api/v1/x?q=hello%20there");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.header("Content-Type"), "application/json; charset=utf-8");
  EXPECT_EQ(r.header("Server"), "fogrig");
  EXPECT_EQ(r.json()["path"], "/api/v1/x");
  EXPECT_EQ(r.json()["q"], "hello there");
}

TEST(Server, KeepAliveServesSeveralRequestsOnOneConnection) {
  Server server(echo);
  auto c = client_for(server);
  for (int i = 0; i < 5; ++i) {
    const auto r = c.post("/r" + std::to_string(i), {{"i", i}});
    EXPECT_EQ(r.status, 200);
    EXPECT_TRUE(r.keep_alive);
    EXPECT_EQ(r.json()["path"], "/r" + std::to_string(i));
  }
  EXPECT_EQ(c.connects(), 1);
  EXPECT_EQ(server.stats().connections, 1u);
  EXPECT_EQ(server.stats().requests, 5u);
}

TEST(Server, PipelinedRequestsAreAnsweredInOrder) {
  Server server(echo);
  auto c = client_for(server);
  c.send_raw(
      "GET /a HTTP/1.1\r\nHost: t\r\n\r\nGET /b HTTP/1.1\r\nHost: t\r\n\r\nGET /c HTTP/1.1\r\nHost: "
      "t\r\n\r\n");
  for (const char* p : {"/a", "/b", "/c"}) EXPECT_EQ(c.read_response().json()["path"], p);
}

TEST(Server, MorePipelinedRequestsThanTheQueueHoldsAreAllAnswered) {
  ServerOptions o;
  o.queue_limit = 2;  // reading pauses at 2 queued responses and resumes as they are written
  Server server(echo, o);
  auto c = client_for(server);
  std::string burst;
  for (int i = 0; i < 20; ++i) burst += "GET /p" + std::to_string(i) + " HTTP/1.1\r\nHost: t\r\n\r\n";
  c.send_raw(burst);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(c.read_response().json()["path"], "/p" + std::to_string(i));
  EXPECT_EQ(server.stats().requests, 20u);
}

TEST(Server, HugeBodyGets413AndTheConnectionCloses) {
  ServerOptions o;
  o.body_limit = 64 * 1024;
  Server server(echo, o);
  auto c = client_for(server);
  EXPECT_EQ(c.request("POST", "/small", std::string(1000, 'x')).status, 200);
  const auto r = c.request("POST", "/big", std::string(1 << 20, 'x'));  // 1 MiB, all of it sent
  EXPECT_EQ(r.status, 413);
  EXPECT_EQ(r.json()["error"]["code"], "payload_too_large");
  EXPECT_FALSE(r.keep_alive);
  // A declared length over the limit is refused before the body is read.
  HttpClient c2 = client_for(server);
  c2.send_raw("POST /big HTTP/1.1\r\nHost: t\r\nContent-Length: 100000000\r\n\r\n");
  EXPECT_EQ(c2.read_response().status, 413);
  EXPECT_TRUE(c2.wait_closed(3s));
}

TEST(Server, MalformedRequestGets400) {
  Server server(echo);
  auto c = client_for(server);
  c.send_raw("GET /x HTTP/1.1\r\nHost: t\r\nContent-Length: banana\r\n\r\n");
  const auto r = c.read_response();
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(r.json()["error"]["code"], "bad_request");
  auto c2 = client_for(server);
  c2.send_raw("GET nopath HTTP/1.1\r\nHost: t\r\n\r\n");
  const auto r2 = c2.read_response();
  EXPECT_EQ(r2.status, 400);
  EXPECT_EQ(r2.json()["error"]["field"], "target");
}

TEST(Server, HandlerExceptionBecomes500) {
  Server server([](const Request&) -> Response { throw std::runtime_error("kaput"); });
  auto c = client_for(server);
  const auto r = c.get("/");
  EXPECT_EQ(r.status, 500);
  EXPECT_EQ(r.json()["error"]["message"], "kaput");
  EXPECT_EQ(c.get("/").status, 500);  // the connection survives
  EXPECT_EQ(c.connects(), 1);
}

TEST(Server, ReadTimeoutClosesAHalfSentRequest) {
  ServerOptions o;
  o.read_timeout = 300ms;
  Server server(echo, o);
  auto c = client_for(server);
  const auto t0 = std::chrono::steady_clock::now();
  c.send_raw("GET /slow HTTP/1.1\r\nHost: t\r\n");  // never finished
  std::this_thread::sleep_for(100ms);
  c.send_raw("X-Trickle: 1\r\n");  // trickling bytes does not extend the deadline
  EXPECT_TRUE(c.wait_closed(3s));
  const auto waited = std::chrono::steady_clock::now() - t0;
  EXPECT_GE(waited, 280ms);
  EXPECT_LT(waited, 2s);
  // An idle keep-alive connection is closed by the same timer.
  auto idle = client_for(server);
  EXPECT_EQ(idle.get("/one").status, 200);
  EXPECT_TRUE(idle.wait_closed(3s));
}

// Over the per-address cap a connection gets 503 too_many_connections and is closed at once;
// the connections already open keep working, and a place freed is taken again.
TEST(Server, ConnectionsOverTheCapAre503AndClosed) {
  ServerOptions o;
  o.max_connections_per_address = 3;
  Server server(echo, o);
  std::vector<HttpClient> held;
  for (int i = 0; i < 3; ++i) {
    held.push_back(client_for(server));
    ASSERT_EQ(held.back().get("/held").status, 200);  // connected and kept alive
  }
  for (int i = 0; i < 4; ++i) {
    auto extra = client_for(server);
    extra.send_raw("GET /x HTTP/1.1\r\nHost: t\r\n\r\n");
    const auto r = extra.read_response();
    EXPECT_EQ(r.status, 503);
    EXPECT_EQ(r.header("Retry-After"), "1");
    EXPECT_EQ(r.json()["error"]["code"], "too_many_connections");
    EXPECT_TRUE(extra.wait_closed(3s));
  }
  EXPECT_EQ(server.stats().rejected, 4u);
  EXPECT_EQ(server.stats().max_connections, 1024u);
  for (auto& c : held) EXPECT_EQ(c.get("/still").status, 200);
  held.front().close();
  ASSERT_TRUE(eventually_true([&] { return server.stats().open_connections == 2; }, 5s));
  auto again = client_for(server);
  EXPECT_EQ(again.get("/again").status, 200);
  // The total cap the same way.
  ServerOptions t;
  t.max_connections = 1;
  Server one(echo, t);
  auto first = client_for(one);
  EXPECT_EQ(first.get("/a").status, 200);
  auto second = client_for(one);
  second.send_raw("GET /b HTTP/1.1\r\nHost: t\r\n\r\n");
  EXPECT_EQ(second.read_response().status, 503);
  EXPECT_EQ(one.stats().max_connections, 1u);
}

TEST(Server, GracefulShutdownLetsTheRequestInFlightFinish) {
  std::promise<void> entered;
  std::promise<void> release;
  auto released = release.get_future().share();
  Server server([&](const Request& req) {
    if (req.path == "/slow") {
      entered.set_value();
      released.wait();
    }
    return echo(req);
  });
  auto idle = client_for(server);
  EXPECT_EQ(idle.get("/warm").status, 200);  // an idle keep-alive connection

  auto in_flight = std::async(std::launch::async, [port = server.port()] {
    HttpClient c("127.0.0.1", port, 5s);
    return c.get("/slow");
  });
  entered.get_future().wait();
  std::atomic<bool> stopped{false};
  auto stopper = std::async(std::launch::async, [&] {
    server.stop();
    stopped = true;
  });
  EXPECT_TRUE(idle.wait_closed(2s));  // the idle one is closed at once
  std::this_thread::sleep_for(200ms);
  EXPECT_FALSE(stopped) << "stop() must wait for the request in flight";
  release.set_value();
  const auto r = in_flight.get();
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.json()["path"], "/slow");
  EXPECT_FALSE(r.keep_alive);  // sent with Connection: close
  stopper.get();
  EXPECT_TRUE(stopped);
  HttpClient late("127.0.0.1", server.port(), 1s);
  EXPECT_THROW(late.get("/"), ClientError);  // no longer accepting
  server.stop();                             // idempotent
}

TEST(Server, ShutdownGraceCutsSlowClients) {
  ServerOptions o;
  o.read_timeout = 30s;
  o.shutdown_grace = 200ms;
  Server server(echo, o);
  auto slow = client_for(server);
  slow.send_raw("GET /x HTTP/1.1\r\nHost: t\r\n");  // a request that never completes
  std::this_thread::sleep_for(50ms);
  const auto t0 = std::chrono::steady_clock::now();
  server.stop();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
  EXPECT_TRUE(slow.wait_closed(1s));
}

TEST(Server, RunsOnACallersIoContext) {
  boost::asio::io_context ioc;
  Server server(ioc, echo);
  std::thread runner([&] { ioc.run(); });
  {
    auto c = client_for(server);
    EXPECT_EQ(c.get("/mine").json()["path"], "/mine");
  }
  server.stop();
  runner.join();  // nothing of the server is left on the io_context
}

TEST(Server, BindErrorsNameTheAddress) {
  Server first(echo);
  ServerOptions o;
  o.port = first.port();
  try {
    Server second(echo, o);
    FAIL() << "second bind to the same port succeeded";
  } catch (const std::system_error& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.1:" + std::to_string(first.port())), std::string::npos)
        << e.what();
  }
  ServerOptions bad;
  bad.bind_address = "not-an-address";
  EXPECT_THROW(Server(echo, bad), std::system_error);
}

}  // namespace
}  // namespace fogrig::web
